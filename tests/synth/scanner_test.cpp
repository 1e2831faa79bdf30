// Scanner oracles: analytic shapes (sphere, capped cylinder, two boxes, a "dressed" sphere) are
// scanned and the fused mesh is compared with the exact surface.
#include "bodyshape/synth/scanner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/makehuman.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

constexpr double kVoxel = 0.005;  // the default voxel size

// Exact signed distance of an axis-aligned box [lo, hi] (negative inside).
double box_sdf(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector3d c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const Eigen::Vector3d q = (p - c).cwiseAbs() - h;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// Exact signed distance of the capped cylinder of radius R around the y axis, y in [y0, y1].
double cylinder_sdf(const Eigen::Vector3d& p, double R, double y0, double y1) {
  const double dx = std::hypot(p.x(), p.z()) - R;
  const double dy = std::abs(p.y() - 0.5 * (y0 + y1)) - 0.5 * (y1 - y0);
  return std::min(std::max(dx, dy), 0.0) + std::hypot(std::max(dx, 0.0), std::max(dy, 0.0));
}

int euler_characteristic(const Mesh& m) {
  return static_cast<int>(m.V.rows() - edges(m.F).rows() + m.F.rows());
}

// Fraction of faces whose normal agrees with the stored vertex normals (orientation check).
double fraction_faces_agreeing_with_normals(const Mesh& m) {
  const Normals fn = face_normals(m.V, m.F);
  int agree = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::RowVector3d n = m.N.row(m.F(f, 0)) + m.N.row(m.F(f, 1)) + m.N.row(m.F(f, 2));
    agree += fn.row(f).dot(n) > 0;
  }
  return static_cast<double>(agree) / static_cast<double>(m.F.rows());
}

Camera camera_looking(const Eigen::Vector3d& from, const Eigen::Vector3d& at, double fov,
                      int pixels, const Eigen::Vector3d& up) {
  Camera c;
  c.position = from;
  c.target = at;
  c.up = up;
  c.vertical_fov = fov;
  c.width = c.height = pixels;
  return c;
}

class SphereScan : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sphere_ = new Mesh(icosphere(kRadius, 5));
    sphere_->V.rowwise() += kCentre.transpose();
    result_ = new ScanResult(scan({*sphere_}));
    std::cout << result_->summary() << "\n";
  }
  static void TearDownTestSuite() {
    delete sphere_;
    delete result_;
  }
  static constexpr double kRadius = 0.3;
  static inline const Eigen::Vector3d kCentre{0.1, 1.0, -0.2};
  static inline Mesh* sphere_ = nullptr;
  static inline ScanResult* result_ = nullptr;
};

TEST_F(SphereScan, VerticesWithinAFractionOfAVoxelOfTheSphere) {
  const Mesh& s = result_->scan;
  ASSERT_GT(s.V.rows(), 10000);
  const Eigen::ArrayXd d =
      ((s.V.rowwise() - kCentre.transpose()).rowwise().norm().array() - kRadius).abs();
  std::cout << "sphere: max |d| = " << d.maxCoeff() * 1e3 << " mm, mean " << d.mean() * 1e3
            << " mm (voxel 5 mm)\n";
  EXPECT_LE(d.maxCoeff(), 0.1 * kVoxel);
  EXPECT_LE(d.mean(), 0.05 * kVoxel);
}

TEST_F(SphereScan, OutwardConsistentNormals) {
  const Mesh& s = result_->scan;
  ASSERT_TRUE(s.has_normals());
  const Eigen::MatrixXd radial = (s.V.rowwise() - kCentre.transpose()).rowwise().normalized();
  const Eigen::ArrayXd cosines = (s.N.array() * radial.array()).rowwise().sum();
  EXPECT_GT(cosines.minCoeff(), 0.99);
  // Every face is counter-clockwise seen from outside.
  const Normals fn = face_normals(s.V, s.F);
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    const Eigen::Vector3d c = (s.V.row(s.F(f, 0)) + s.V.row(s.F(f, 1)) + s.V.row(s.F(f, 2))) / 3.0;
    ASSERT_GT(fn.row(f).dot((c - kCentre).normalized()), 0.9) << "face " << f;
  }
}

TEST_F(SphereScan, WellSeenRegionHasNoHolesAndTheBottomIsAHole) {
  // The default rings are at −15° and +30° elevation: the sphere is seen everywhere except
  // around its bottom pole (rays there are beyond the 80° incidence limit).
  const Eigen::VectorXd sd = signed_distances(sphere_->V, result_->scan);
  double worst_seen = 0;
  for (Eigen::Index i = 0; i < sphere_->V.rows(); ++i) {
    const double lat = std::asin((sphere_->V(i, 1) - kCentre.y()) / kRadius);
    if (lat > -60.0 * M_PI / 180.0) worst_seen = std::max(worst_seen, std::abs(sd(i)));
  }
  // One component with exactly one hole, around the bottom pole: a disc (Euler characteristic 1).
  const auto loops = boundary_loops(result_->scan.F);
  ASSERT_EQ(loops.size(), 1u);
  double highest_rim = -M_PI / 2;
  for (int v : loops[0])
    highest_rim =
        std::max(highest_rim,
                 std::asin(std::clamp((result_->scan.V(v, 1) - kCentre.y()) / kRadius, -1.0, 1.0)));
  std::cout << "sphere: worst distance of a well-seen sphere point to the scan " << worst_seen * 1e3
            << " mm; the hole's rim reaches latitude " << highest_rim * 180 / M_PI << "°\n";
  EXPECT_LE(worst_seen, 0.25 * kVoxel);
  EXPECT_LT(highest_rim, -70.0 * M_PI / 180.0);
  EXPECT_EQ(result_->components_kept, 1);
  EXPECT_EQ(euler_characteristic(result_->scan), 1);
}

TEST_F(SphereScan, DecimatedToACapturesSizeStaysOnTheSphereWithItsHole) {
  // The same scan exported at 3 000 vertices: its vertices are fused ones (on the sphere within
  // a tenth of a voxel), the bottom hole stays one loop, the normals stay outward.
  ScannerOptions o;
  o.max_vertices = 3000;
  const ScanResult r = scan({*sphere_}, o);
  std::cout << r.summary() << "\n";
  const Mesh& s = r.scan;
  EXPECT_LE(s.V.rows(), 3000);
  EXPECT_GE(s.V.rows(), 2900);
  EXPECT_EQ(r.fused_vertices, std::size_t(result_->scan.V.rows()));
  EXPECT_GT(r.decimation_seconds, 0);
  const Eigen::ArrayXd d =
      ((s.V.rowwise() - kCentre.transpose()).rowwise().norm().array() - kRadius).abs();
  EXPECT_LE(d.maxCoeff(), 0.1 * kVoxel);
  EXPECT_EQ(boundary_loops(s.F).size(), 1u);
  EXPECT_EQ(euler_characteristic(s), 1);
  ASSERT_TRUE(s.has_normals());
  const Eigen::MatrixXd radial = (s.V.rowwise() - kCentre.transpose()).rowwise().normalized();
  EXPECT_GT((s.N.array() * radial.array()).rowwise().sum().minCoeff(), 0.9);
  // A target above the fused size leaves the scan as it is.
  o.max_vertices = int(result_->scan.V.rows());
  EXPECT_EQ(scan({*sphere_}, o).scan.V, result_->scan.V);
}

TEST(Scanner, SphereSeenFromEverySideIsClosed) {
  Mesh s = icosphere(0.3, 4);
  ScannerOptions o;
  o.cameras_per_ring = 6;
  o.pixel_size = 0.003;
  o.extra_cameras = {camera_looking({0, 2.5, 0}, {0, 0, 0}, 0.5, 400, Eigen::Vector3d::UnitZ()),
                     camera_looking({0, -2.5, 0}, {0, 0, 0}, 0.5, 400, Eigen::Vector3d::UnitZ())};
  const ScanResult r = scan({s}, o);
  EXPECT_EQ(r.num_cameras, 14);
  EXPECT_TRUE(boundary_loops(r.scan.F).empty());
  EXPECT_EQ(euler_characteristic(r.scan), 2);  // a closed sphere
  EXPECT_EQ(r.components_kept, 1);
  const Eigen::ArrayXd d = (r.scan.V.rowwise().norm().array() - 0.3).abs();
  EXPECT_LE(d.maxCoeff(), 0.25 * kVoxel);
}

TEST(Scanner, CappedCylinderWithinAFractionOfAVoxel) {
  const double R = 0.15, y0 = 0.5, y1 = 1.5;
  Mesh c = cylinder(R, R, y1 - y0, 160, 40);
  c.V.col(1).array() += y0;
  const ScanResult r = scan({c});
  std::cout << r.summary() << "\n";
  double worst = 0, worst_smooth = 0, mean = 0;
  for (Eigen::Index i = 0; i < r.scan.V.rows(); ++i) {
    const Eigen::Vector3d p = r.scan.V.row(i);
    const double d = std::abs(cylinder_sdf(p, R, y0, y1));
    mean += d;
    worst = std::max(worst, d);
    // Away from the two rims (sharp 90° edges, which the TSDF rounds off by construction).
    const double to_rim = std::hypot(std::hypot(p.x(), p.z()) - R,
                                     std::min(std::abs(p.y() - y0), std::abs(p.y() - y1)));
    if (to_rim > 2 * kVoxel) worst_smooth = std::max(worst_smooth, d);
  }
  mean /= static_cast<double>(r.scan.V.rows());
  std::cout << "cylinder: max |d| = " << worst * 1e3 << " mm (" << worst_smooth * 1e3
            << " mm away from the rims), mean " << mean * 1e3 << " mm\n";
  EXPECT_LE(worst, 0.35 * kVoxel);
  EXPECT_LE(worst_smooth, 0.2 * kVoxel);
  EXPECT_LE(mean, 0.05 * kVoxel);
  // The bottom cap faces the floor: no camera sees it, so it is a hole; the top cap is seen.
  EXPECT_EQ(boundary_loops(r.scan.F).size(), 1u);
  int top = 0, bottom = 0;
  for (Eigen::Index i = 0; i < r.scan.V.rows(); ++i) {
    if (std::hypot(r.scan.V(i, 0), r.scan.V(i, 2)) < 0.5 * R) {
      top += std::abs(r.scan.V(i, 1) - y1) < kVoxel;
      bottom += std::abs(r.scan.V(i, 1) - y0) < kVoxel;
    }
  }
  EXPECT_GT(top, 100);
  EXPECT_EQ(bottom, 0);
  EXPECT_GT(fraction_faces_agreeing_with_normals(r.scan), 0.999);
}

TEST(Scanner, NarrowGapIsAHoleNotABridge) {
  // Two boxes with a 4 cm gap between them (normal to x): the cameras see only the mouths of
  // the gap, so its inner walls are a hole and nothing spans the gap.
  const double g = 0.04;
  const Eigen::Vector3d lo1(-0.25, 0.5, -0.25), hi1(-0.5 * g, 1.1, 0.25);
  const Eigen::Vector3d lo2(0.5 * g, 0.5, -0.25), hi2(0.25, 1.1, 0.25);
  const ScanResult r = scan({box(lo1, hi1, 20), box(lo2, hi2, 20)});
  std::cout << r.summary() << "\n";
  double worst = 0;
  int in_gap = 0;
  for (Eigen::Index i = 0; i < r.scan.V.rows(); ++i) {
    const Eigen::Vector3d p = r.scan.V.row(i);
    worst = std::max(worst, std::abs(std::min(box_sdf(p, lo1, hi1), box_sdf(p, lo2, hi2))));
    // Strictly inside the gap, away from the walls: a bridge would put vertices here.
    if (std::abs(p.x()) < 0.5 * g - kVoxel && p.y() > 0.5 && p.y() < 1.1 && std::abs(p.z()) < 0.25)
      ++in_gap;
  }
  std::cout << "boxes: max |d| = " << worst * 1e3 << " mm, vertices inside the gap " << in_gap
            << "\n";
  EXPECT_EQ(in_gap, 0);
  // Sharp box edges are rounded by up to about half a voxel; nothing else is off the surface.
  EXPECT_LE(worst, 0.6 * kVoxel);
  // The deep middle of both inner walls is unseen: far from any scan surface.
  Vertices wall(2, 3);
  wall << -0.5 * g, 0.8, 0.0, 0.5 * g, 0.8, 0.0;
  const Eigen::VectorXd sd = signed_distances(wall, r.scan);
  EXPECT_GT(std::abs(sd(0)), 0.05);
  EXPECT_GT(std::abs(sd(1)), 0.05);
  EXPECT_GE(boundary_loops(r.scan.F).size(), 2u);
}

TEST(Scanner, InnerBodyLiesInsideTheScanOfItsClothing) {
  // A "body" (sphere) wearing a "belt" (a wider closed cylinder around its middle): the scan
  // is the outer surface of the union; every body vertex is inside or on it.
  Mesh body = icosphere(0.3, 4);
  Mesh belt = cylinder(0.32, 0.32, 0.2, 128, 8);
  belt.V.col(1).array() -= 0.1;
  const ScanResult r = scan({body, belt});
  const double inside = fraction_inside(body.V, r.scan, 0.25 * kVoxel);
  const Eigen::VectorXd sd = signed_distances(body.V, r.scan);
  int covered = 0, covered_inside = 0;
  for (Eigen::Index i = 0; i < body.V.rows(); ++i)
    if (std::abs(body.V(i, 1)) < 0.08) ++covered, covered_inside += sd(i) < -0.015;
  std::cout << "dressed sphere: fraction inside " << inside << ", under the belt " << covered_inside
            << "/" << covered << " at least 15 mm inside\n";
  EXPECT_GE(inside, 0.99);
  EXPECT_GT(covered, 0);
  EXPECT_EQ(covered_inside, covered);  // the scan follows the belt, not the body, there
}

TEST(Scanner, SingleSheetGarmentIsScannedAsOneSurface) {
  // Clothes are open single sheets (zero thickness), seen from outside and, through their
  // openings, from inside. A sphere wearing an open tube (a cylinder without caps).
  Mesh body = icosphere(0.3, 4);
  Mesh tube = cylinder(0.33, 0.33, 0.3, 128, 8);
  tube.V.col(1).array() -= 0.15;
  std::vector<int> side;
  for (Eigen::Index f = 0; f < tube.F.rows(); ++f) {
    bool cap = false;
    for (int k = 0; k < 3; ++k)
      cap |= std::hypot(tube.V(tube.F(f, k), 0), tube.V(tube.F(f, k), 2)) < 0.3;
    if (!cap) side.push_back(static_cast<int>(f));
  }
  tube = submesh(tube, side);
  ASSERT_EQ(boundary_loops(tube.F).size(), 2u);
  const std::vector<Mesh> meshes = {body, tube};
  ScannerOptions o;
  const auto maps = render_depth_maps(meshes, scanner_cameras(bounding_box(body.V), o), o);
  ScanResult r;
  r.scan = fuse_depth_maps(maps, o, &r);
  std::cout << r.summary() << "\n";
  // Every scan vertex is on the body or on the sheet (either side of it).
  const Eigen::ArrayXd db = signed_distances(r.scan.V, body).array().abs();
  const Eigen::ArrayXd dt = signed_distances(r.scan.V, tube).array().abs();
  const Eigen::ArrayXd d = db.min(dt);
  // The body vertices a camera sees (above and below the tube) are inside or on the scan.
  const std::vector<char> seen = visible_points(body.V, maps, 0.002);
  Vertices seen_v(std::count(seen.begin(), seen.end(), 1), 3);
  for (Eigen::Index i = 0, k = 0; i < body.V.rows(); ++i)
    if (seen[static_cast<std::size_t>(i)]) seen_v.row(k++) = body.V.row(i);
  const double inside = fraction_inside(seen_v, r.scan, 0.5 * kVoxel);
  std::cout << "sheet: max distance of a scan vertex to body or sheet " << d.maxCoeff() * 1e3
            << " mm, mean " << d.mean() * 1e3 << " mm; " << seen_v.rows() << "/" << body.V.rows()
            << " body vertices seen, fraction inside the scan " << inside << "\n";
  EXPECT_LE(d.maxCoeff(), 0.25 * kVoxel);
  // Measured 98.7 %: the misses are seen body vertices at the edge of the tube's shadow, where
  // the masked extraction stops a voxel short and the side of the open rim is undefined.
  EXPECT_GE(inside, 0.98);
  // Body top, body bottom, tube: three surfaces (the tube hides the body's middle).
  EXPECT_EQ(r.components_kept, 3);
  // With the inside of the sheet fused too, the scan gets a second, inward-facing wall.
  o.drop_back_face_hits = false;
  const Mesh both =
      fuse_depth_maps(render_depth_maps(meshes, scanner_cameras(bounding_box(body.V), o), o), o);
  const Eigen::ArrayXd d2 = signed_distances(both.V, body)
                                .array()
                                .abs()
                                .min(signed_distances(both.V, tube).array().abs());
  std::cout << "sheet, both sides fused: max distance " << d2.maxCoeff() * 1e3 << " mm\n";
  EXPECT_GT(d2.maxCoeff(), d.maxCoeff());
}

TEST(Scanner, TinyComponentsAreDropped) {
  Mesh big = icosphere(0.3, 4), speck = icosphere(0.008, 2);
  speck.V.rowwise() += Eigen::RowVector3d(0.6, 0, 0);
  ScannerOptions o;
  o.pixel_size = 0.004;
  const ScanResult r = scan({big, speck}, o);
  EXPECT_EQ(r.components_kept, 1);
  EXPECT_EQ(r.components_dropped, 1);
  EXPECT_LT(r.scan.V.col(0).maxCoeff(), 0.31);
  o.min_component_faces = 0;
  const ScanResult all = scan({big, speck}, o);
  EXPECT_EQ(all.components_kept, 2);
  EXPECT_GT(all.scan.V.col(0).maxCoeff(), 0.59);
}

TEST(Scanner, DeterministicAndDepthMapsMatchTheGeometry) {
  Mesh s = icosphere(0.3, 3);
  ScannerOptions o;
  o.pixel_size = 0.005;
  o.voxel_size = 0.01;
  const ScanResult a = scan({s}, o), b = scan({s}, o);
  ASSERT_EQ(a.scan.V.rows(), b.scan.V.rows());
  EXPECT_EQ(a.scan.V, b.scan.V);
  EXPECT_EQ(a.scan.F, b.scan.F);
  // Depth of the central pixel of a camera looking at the sphere centre from distance 2.5 m:
  // the sphere (facets of a level-3 icosphere) is hit at 2.5 − 0.3 within the facet error.
  const Camera cam = camera_looking({0, 0, 2.5}, {0, 0, 0}, 0.3, 101, Eigen::Vector3d::UnitY());
  const auto maps = render_depth_maps({s}, {cam}, o);
  ASSERT_EQ(maps.size(), 1u);
  EXPECT_NEAR(maps[0].depth[50 * 101 + 50], 2.2, 2e-3);
  EXPECT_NEAR(maps[0].normal[50 * 101 + 50].z(), 1.0, 1e-2);  // facet normal
  EXPECT_FALSE(std::isfinite(maps[0].depth[0]));              // the corner ray misses the sphere
}

TEST(Scanner, SignedDistancesMatchTheAnalyticSphere) {
  const Mesh s = icosphere(1.0, 4);
  Vertices p(5, 3);
  p << 0, 0, 2, 0, 0, 0.5, 0.3, -0.2, 0.1, 1.5, 1.5, 0, 0, -0.9, 0;
  const Eigen::VectorXd sd = signed_distances(p, s);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    EXPECT_NEAR(sd(i), p.row(i).norm() - 1.0, 2e-3) << "point " << i;
  EXPECT_DOUBLE_EQ(fraction_inside(p, s), 3.0 / 5.0);
  EXPECT_THROW(signed_distances(p, Mesh{}), InvalidInput);
}

TEST(Scanner, RejectsBadOptions) {
  const Mesh s = icosphere(0.3, 2);
  ScannerOptions o;
  o.voxel_size = 0;
  EXPECT_THROW(scan({s}, o), InvalidInput);
  o = {};
  o.camera_distance = 0.2;  // inside the bounding ball
  EXPECT_THROW(scan({s}, o), InvalidInput);
  o = {};
  o.cameras_per_ring = 0;
  EXPECT_THROW(scan({s}, o), InvalidInput);
  o = {};
  o.truncation = 0.001;  // less than a voxel
  EXPECT_THROW(scan({s}, o), InvalidInput);
  for (int n : {-1, 1, 99}) {
    o = {};
    o.max_vertices = n;
    EXPECT_THROW(scan({s}, o), InvalidInput) << n;
  }
  EXPECT_THROW(scan({}, {}), InvalidInput);
  Mesh broken = s;
  broken.F(0, 0) = 100000;
  EXPECT_THROW(scan({broken}), InvalidInput);
}

TEST(Scanner, BareMakeHumanBodyScanLiesOnTheBody) {
  // The scan of the bare body lies within 5 mm (one voxel) of the body surface for 95 % of its
  // vertices, and the body vertices a camera sees lie inside or on the scan: the scanner adds no
  // surface that is not there and loses none that it sees.
  const Mesh body = read_base_body(testing::makehuman_dir()).body();
  ScannerOptions o;
  const BoundingBox box = bounding_box(body.V);
  const auto cams = scanner_cameras(box, o);
  const auto maps = render_depth_maps({body}, cams, o);
  ScanResult r;
  r.scan = fuse_depth_maps(maps, o, &r);
  std::cout << r.summary() << "\n";
  const Eigen::ArrayXd d = signed_distances(r.scan.V, body).array().abs();
  const double within = static_cast<double>((d <= 0.005).count()) / static_cast<double>(d.size());
  const std::vector<char> seen = visible_points(body.V, maps, 0.002);
  Vertices seen_v(std::count(seen.begin(), seen.end(), 1), 3);
  for (Eigen::Index i = 0, k = 0; i < body.V.rows(); ++i)
    if (seen[static_cast<std::size_t>(i)]) seen_v.row(k++) = body.V.row(i);
  // "On" the scan: within the 5 mm of the first criterion. Thin features (lips, toe tips) come
  // out up to ~4 mm thinner at 5 mm voxels, so at half a voxel the fraction is ~99.0 %.
  const double inside = fraction_inside(seen_v, r.scan, 0.005);
  const double inside_half_voxel = fraction_inside(seen_v, r.scan, 0.5 * kVoxel);
  int loops = static_cast<int>(boundary_loops(r.scan.F).size());
  std::cout << "bare body: " << within * 100 << " % of scan vertices within 5 mm (max "
            << d.maxCoeff() * 1e3 << " mm, mean " << d.mean() * 1e3 << " mm); " << seen_v.rows()
            << "/" << body.V.rows() << " body vertices seen, " << inside * 100
            << " % of them inside or on the scan (within 5 mm; " << inside_half_voxel * 100
            << " % within 2.5 mm); " << loops << " boundary loops\n";
  EXPECT_GE(within, 0.95);
  EXPECT_GE(inside, 0.99);
  EXPECT_GT(seen_v.rows(), body.V.rows() / 2);
  EXPECT_EQ(r.components_kept, 1);
  EXPECT_GE(loops, 1);  // unseen regions (soles at least) are holes
}

TEST(Scanner, DressedMakeHumanBodyLiesInsideItsScan) {
  // The scan of a dressed body lies outside or on the body (body inside the scan) for at least
  // 99 % of the body vertices that a camera sees (the body is under the clothing, as the method
  // assumes). "Sees" is taken in the stronger sense: the body vertices the cameras would see on
  // the bare body (rendered alone with the same cameras), most of which are covered by the
  // clothes in the dressed scan. The body vertices "directly visible" on the dressed subject
  // (depth within 2 mm of a camera's: skin, and body under cloth closer than 2 mm) are held to
  // 97 % only: the misses are body vertices at the rims of the cloth, where the TSDF rounds the
  // step from skin to cloth.
  const BodyFactory factory(testing::makehuman_dir());
  ShapeParameters p;
  p.macro.gender = 1.0;
  const Subject s = make_subject(factory, p);
  const PosedSubject posed = pose_subject(factory, s, standard_pose(factory).pose);
  const Mesh body = body_of(factory, posed.V);
  const Mesh suit =
      posed_proxy(factory, factory.proxy(factory.clothes_path("male_casualsuit01")), s, posed);
  const Mesh shoes = posed_proxy(factory, factory.proxy(factory.clothes_path("shoes01")), s, posed);
  ScannerOptions o;  // 5 mm voxels, 16 cameras
  const auto cams = scanner_cameras(bounding_box(body.V), o);
  const auto maps = render_depth_maps({body, suit, shoes}, cams, o);
  ScanResult r;
  r.scan = fuse_depth_maps(maps, o, &r);
  std::cout << r.summary() << "\n";
  auto rows = [](const Vertices& V, const std::vector<char>& keep) {
    Vertices out(std::count(keep.begin(), keep.end(), 1), 3);
    for (Eigen::Index i = 0, k = 0; i < V.rows(); ++i)
      if (keep[static_cast<std::size_t>(i)]) out.row(k++) = V.row(i);
    return out;
  };
  const Vertices seen_bare =
      rows(body.V, visible_points(body.V, render_depth_maps({body}, cams, o), 0.002));
  const Vertices seen_dressed = rows(body.V, visible_points(body.V, maps, 0.002));
  // "On" the scan: within 5 mm, as for the bare body (thin features come out thinner).
  const double inside = fraction_inside(seen_bare, r.scan, 0.005);
  const double inside_exposed = fraction_inside(seen_dressed, r.scan, 0.005);
  const double inside_all = fraction_inside(body.V, r.scan, 0.005);
  std::cout << "dressed body (male_casualsuit01 + shoes01): of the " << seen_bare.rows()
            << " body vertices the cameras see on the bare body, " << inside * 100
            << " % are inside or on the dressed scan (within 5 mm); of the " << seen_dressed.rows()
            << " still directly visible when dressed, " << inside_exposed * 100 << " %; all "
            << body.V.rows() << " body vertices: " << inside_all * 100 << " %\n";
  EXPECT_GE(inside, 0.99);
  EXPECT_GE(inside_exposed, 0.97);
  EXPECT_GT(seen_bare.rows(), body.V.rows() / 2);
  EXPECT_LT(seen_dressed.rows(), seen_bare.rows());  // the clothes hide part of the body
}

}  // namespace
}  // namespace bodyshape
