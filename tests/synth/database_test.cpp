#include "bodyshape/synth/database.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/synth/scanner.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

const BodyFactory& factory() {
  static const BodyFactory f(testing::makehuman_dir());
  return f;
}

TEST(Subject, JointsMatchTheRigAndFollowThePose) {
  const Subject s = make_subject(factory(), ShapeParameters{});
  // The 18 joints equal the collapsed skeleton of the skeleton module (DESIGN §3).
  const Skeleton ref = makehuman_skeleton(factory().rig(), s.rest);
  EXPECT_LT((s.skeleton.joints - ref.joints).cwiseAbs().maxCoeff(), 1e-12);
  // Standard pose: posing changes nothing.
  const PosedSubject rest = pose_subject(factory(), s, standard_pose(factory()).pose);
  EXPECT_LT((rest.V - s.rest).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((rest.joints - s.skeleton.joints).cwiseAbs().maxCoeff(), 1e-12);
  // In a library pose, each joint moved rigidly with its MakeHuman bone must agree with the
  // joint recomputed from the posed vertices (MakeHuman joints are means of vertex lists that
  // are skinned along): two independent routes to the same point.
  for (int i = 0; i < 4; ++i) {
    const PosedSubject p = pose_subject(factory(), s, library_pose(factory(), s, i).pose);
    const Skeleton from_vertices = makehuman_skeleton(factory().rig(), p.V);
    const double worst = (p.joints - from_vertices.joints).rowwise().norm().maxCoeff();
    EXPECT_LT(worst, 0.03) << factory().poses()[size_t(i)].first;
    EXPECT_TRUE(p.V.allFinite());
  }
}

TEST(Database, SameSeedSameFilesAndOneTopology) {
  testing::TempDir a, b;
  DatabaseOptions o;
  o.subjects = 3;
  o.postures = 3;
  o.seed = 42;
  o.resolution = "proxy:female1605";
  o.out = a.path();
  const DatabaseResult ra = generate_database(factory(), o);
  EXPECT_EQ(ra.meshes, 9);
  o.out = b.path();
  generate_database(factory(), o);
  EXPECT_EQ(read_text_file(a / "database.json"), read_text_file(b / "database.json"));
  const Database db = read_database(a.path());
  ASSERT_EQ(db.meshes.size(), 9u);
  EXPECT_EQ(db.shapes.size(), 3u);
  Mesh first;
  for (const auto& e : db.meshes) {
    const Mesh m = read_mesh(e.file);
    EXPECT_EQ(read_text_file(e.file),
              read_text_file(b.path() / std::filesystem::relative(e.file, a.path())));
    EXPECT_EQ(m.V.rows(), db.num_vertices);
    EXPECT_TRUE(m.V.allFinite());
    if (first.F.rows() == 0) first = m;
    EXPECT_EQ(m.F, first.F);  // every mesh in the same topology
    EXPECT_EQ(e.standard, e.posture == 0);
  }
  // A different seed gives different bodies.
  testing::TempDir c;
  o.seed = 43;
  o.out = c.path();
  generate_database(factory(), o);
  EXPECT_NE(read_text_file(a / "database.json"), read_text_file(c / "database.json"));
}

// A database.json whose mesh path leads out of its folder is refused, naming the file and the
// path, before any mesh is read.
TEST(Database, MeshPathsOutsideTheFolderAreRefused) {
  testing::TempDir tmp;
  std::filesystem::create_directories(tmp / "db");
  write_text_atomic(tmp / "outside.ply", "not read");
  nlohmann::json joints = nlohmann::json::array();
  for (int k = 0; k < kNumJoints; ++k) joints.push_back({0.0, 0.0, 0.0});
  for (const std::string file : {std::string("../outside.ply"), (tmp / "outside.ply").string()}) {
    const nlohmann::json j = {{"format", "bodyshape-database"},
                              {"version", 1},
                              {"topology", {{"name", "proxy:female1605"}, {"num_vertices", 3}}},
                              {"meshes",
                               {{{"file", file},
                                 {"subject", 0},
                                 {"posture", 0},
                                 {"standard", true},
                                 {"joints", joints}}}},
                              {"subjects", nlohmann::json::array()}};
    write_text_atomic(tmp / "db/database.json", j.dump());
    try {
      read_database(tmp / "db");
      ADD_FAILURE() << "accepted " << file;
    } catch (const IOError& e) {
      EXPECT_EQ(e.path(), (tmp / "db/database.json").string());
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    }
  }
}

TEST(Database, FullResolutionAndPaperSchedule) {
  const auto k = paper_posture_schedule(114);
  int total = 0, most = 0;
  for (int v : k) {
    total += v;
    most = std::max(most, v);
  }
  EXPECT_EQ(total, 520);
  EXPECT_EQ(most, 35);
  testing::TempDir a;
  DatabaseOptions o;
  o.subjects = 2;
  o.postures = 2;
  o.out = a.path();
  const DatabaseResult r = generate_database(factory(), o);
  EXPECT_EQ(r.num_vertices, 13380);
  const Database db = read_database(a.path());
  for (const auto& e : db.meshes) EXPECT_EQ(read_mesh(e.file).V.rows(), 13380);
  EXPECT_THROW(read_database(a.path() / "nothing"), IOError);
  o.resolution = "proxy:nonexistent";
  EXPECT_THROW(generate_database(factory(), o), InvalidInput);
}

}  // namespace
}  // namespace bodyshape

namespace bodyshape {
namespace {

double quantile(Eigen::VectorXd v, double q) {
  std::sort(v.data(), v.data() + v.size());
  return v(static_cast<Eigen::Index>(q * double(v.size() - 1)));
}

TEST(Subject, PosedClothesStayOutsideTheBody) {
  // DESIGN §8: clothes are fitted in the rest pose and posed with weights interpolated from their
  // reference vertices; posed, they must still lie outside or on the posed body.
  struct Case {
    double gender;
    const char* garment;
  } cases[] = {{1.0, "male_casualsuit01"}, {0.0, "female_sportsuit01"}, {1.0, "male_worksuit01"}};
  for (const auto& c : cases) {
    ShapeParameters p;
    p.macro.gender = c.gender;
    const Subject s = make_subject(factory(), p);
    const ProxyFit& fit = factory().proxy(factory().clothes_path(c.garment));
    for (int pose = 0; pose < 3; ++pose) {
      const SubjectPose sp =
          pose == 0 ? standard_pose(factory()) : library_pose(factory(), s, 2 * pose);
      const PosedSubject posed = pose_subject(factory(), s, sp.pose);
      const Mesh garment = posed_proxy(factory(), fit, s, posed);
      const Eigen::VectorXd d = signed_distances(garment.V, body_of(factory(), posed.V));
      const double q01 = quantile(d, 0.01), q99 = quantile(d, 0.99);
      EXPECT_GT(q01, -0.008) << c.garment << " " << sp.source;
      EXPECT_LT(q99, 0.06) << c.garment << " " << sp.source;
      std::printf("%s %-18s 1%% %+.1f mm  99%% %.1f mm\n", c.garment, sp.source.c_str(), q01 * 1000,
                  q99 * 1000);
    }
  }
}

}  // namespace
}  // namespace bodyshape

namespace bodyshape {
namespace {

double segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

TEST(Landmarks, EachLandmarkIsNearestToItsBodyPart) {
  // The nearest of the 17 bone segments of the subject's skeleton is the expected one (a
  // landmark at a joint may be nearest to either bone meeting there), on the right side.
  const Subject s = make_subject(factory(), ShapeParameters{});
  const LandmarkPositions P = landmark_positions(s.rest, hm08_landmarks());
  using namespace bone;
  const std::vector<std::vector<int>> expected = {{kHead},
                                                  {kHead, kUpperBack, kClavicleL, kClavicleR},
                                                  {kLowerBack, kUpperBack},
                                                  {kLowerBack, kHipL, kHipR},
                                                  {kClavicleL, kUpperarmL},
                                                  {kClavicleR, kUpperarmR},
                                                  {kUpperarmL, kForearmL},
                                                  {kUpperarmR, kForearmR},
                                                  {kForearmL},
                                                  {kForearmR},
                                                  {kThighL, kShinL},
                                                  {kThighR, kShinR},
                                                  {kShinL, kFootL},
                                                  {kShinR, kFootR}};
  for (int k = 0; k < kNumLandmarks; ++k) {
    int best = -1;
    double bd = 1e9;
    for (int b = 0; b < kNumBones; ++b) {
      const double d =
          segment_distance(P.row(k).transpose(), s.skeleton.joints.row(kBoneFrom[b]).transpose(),
                           s.skeleton.joints.row(kBoneTo[b]).transpose());
      if (d < bd) {
        bd = d;
        best = b;
      }
    }
    const auto& ok = expected[size_t(k)];
    EXPECT_NE(std::find(ok.begin(), ok.end(), best), ok.end())
        << kLandmarkNames[size_t(k)] << " is nearest to " << kBoneNames[size_t(best)];
  }
}

}  // namespace
}  // namespace bodyshape
