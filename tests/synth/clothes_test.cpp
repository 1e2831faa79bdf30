#include "bodyshape/synth/clothes.h"

#include <gtest/gtest.h>

#include <iostream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/population.h"
#include "synth_test_util.h"

namespace bodyshape {
namespace {

using testing::makehuman_dir;
using testing::shared_makehuman_model;

std::vector<std::filesystem::path> all_fit_files() {
  std::vector<std::filesystem::path> out;
  for (const char* dir : {"clothes", "proxymeshes"}) {
    for (const auto& e : std::filesystem::recursive_directory_iterator(makehuman_dir() / dir)) {
      const auto ext = e.path().extension();
      if (ext == ".mhclo" || ext == ".proxy") out.push_back(e.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// A tiny hand-made proxy: 3 garment vertices bound to a 5-vertex "body".
struct TinyProxy {
  testing::TempDir dir;
  std::filesystem::path file = dir / "tiny.proxy";
  explicit TinyProxy(const std::string& verts_section, const std::string& extra = "") {
    write_text_atomic(dir / "tiny.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write_text_atomic(file,
                      "# tiny\nname tiny one\nobj_file tiny.obj\n"
                      "x_scale 0 1 2.0\ny_scale 0 2 4.0\nz_scale 3 4 1.0\n" +
                          extra + "verts 0\n" + verts_section);
  }
};

TEST(ProxyReader, TinyFileAndHandComputedFit) {
  // Vertex 0 copies body vertex 4; vertex 1 is the centroid of 0,1,2 plus an offset; vertex 2
  // has barycentric weights only.
  TinyProxy t("4\n0 1 2 0.25 0.25 0.5 1 2 3\n 1  2  3 0.5 0.5 0\n",
              "delete_verts\n4 0 - 2\nmaterial x.mhmat\nz_depth 7\n");
  const ProxyFit fit = read_proxy(t.file, 5);
  EXPECT_EQ(fit.name, "tiny one");
  EXPECT_EQ(fit.delete_verts, (std::vector<int>{0, 1, 2, 4}));
  EXPECT_EQ(fit.z_depth, 7);
  EXPECT_EQ(fit.mesh.num_vertices(), 3);
  EXPECT_EQ(fit.mesh.num_faces(), 1);
  EXPECT_TRUE(fit.has_scale);
  EXPECT_DOUBLE_EQ(fit.scale_den(1), 0.4);  // decimetres → metres
  EXPECT_DOUBLE_EQ(fit.offset(1, 2), 0.3);
  EXPECT_EQ(fit.ref.row(0), Eigen::RowVector3i(4, 4, 4));
  Vertices p(5, 3);
  p << 0, 0, 0,  //
      1, 0, 0,   //
      0, 2, 0,   //
      0, 0, 1,   //
      5, 6, 3;
  // scale: x = |p0.x − p1.x| / 0.2 = 5, y = |p0.y − p2.y| / 0.4 = 5, z = |p3.z − p4.z| / 0.1 = 20.
  EXPECT_TRUE(proxy_scale(fit, p).isApprox(Eigen::Vector3d(5, 5, 20)));
  const Vertices V = fit_proxy(fit, p);
  EXPECT_TRUE(V.row(0).isApprox(Eigen::RowVector3d(5, 6, 3)));
  // 0.25 p0 + 0.25 p1 + 0.5 p2 = (0.25, 1, 0); offset (0.1, 0.2, 0.3) ⊙ (5, 5, 20) = (0.5, 1, 6).
  EXPECT_TRUE(V.row(1).isApprox(Eigen::RowVector3d(0.75, 2, 6)));
  EXPECT_TRUE(V.row(2).isApprox(Eigen::RowVector3d(0.5, 1, 0)));
}

TEST(ProxyReader, RejectsBadFilesWithPathAndLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"4\n0 1 9 0.25 0.25 0.5 1 2 3\n1 2 3 0.5 0.5 0\n", ":9: vertex index 9 outside"},
      {"4\n0 1 2 0.25 0.25\n1 2 3 0.5 0.5 0\n", ":9: expected 'a b c w1 w2 w3"},
      {"4\n0 1 2 0.25 nan 0.5\n1 2 3 0.5 0.5 0\n", ":9: non-finite"},
      {"4\n0 1 2 0.25 0.25 0.5 1 2 x\n1 2 3 0.5 0.5 0\n", ":9: bad number 'x'"},
      {"4\n1\n", "2 reference lines but tiny.obj has 3 vertices"},
  };
  for (const auto& [verts, expected] : cases) {
    TinyProxy t(verts);
    try {
      read_proxy(t.file, 5);
      ADD_FAILURE() << "no error for " << verts;
    } catch (const IOError& e) {
      EXPECT_NE(
          std::string(e.what()).find(t.file.string() + (expected[0] == ':' ? "" : ": ") + expected),
          std::string::npos)
          << e.what();
    }
  }
  TinyProxy zero_den("4\n1\n2\n", "x_scale 0 1 0\n");
  EXPECT_THROW(read_proxy(zero_den.file, 5), IOError);
  testing::TempDir dir;
  write_text_atomic(dir / "noobj.proxy", "name x\nverts 0\n1\n");
  EXPECT_THROW(read_proxy(dir / "noobj.proxy", 5), IOError);
}

TEST(ProxyReader, AllAssetsLoadAndAreConsistentWithTheBaseMesh) {
  const auto& model = shared_makehuman_model();
  const Vertices& base = model.base_mesh().V;
  const auto files = all_fit_files();
  EXPECT_EQ(files.size(), 27u);  // 20 clothes + 7 proxies
  for (const auto& f : files) {
    SCOPED_TRACE(f.string());
    const ProxyFit fit = read_proxy(f);
    EXPECT_FALSE(fit.name.empty());
    EXPECT_EQ(fit.ref.rows(), fit.mesh.num_vertices());
    EXPECT_GT(fit.mesh.num_faces(), 0);
    EXPECT_LT(fit.ref.maxCoeff(), kMakeHumanVertexCount);
    // Weights are (extrapolated) barycentric: each row sums to 1.
    EXPECT_LT((fit.weight.rowwise().sum().array() - 1.0).abs().maxCoeff(), 2e-4);
    // den is a distance on the body the item was modelled on (base, or a male or female
    // default), so the scale is near 1 on base.obj.
    ASSERT_TRUE(fit.has_scale);
    const Eigen::Vector3d s = proxy_scale(fit, base);
    EXPECT_LT((s - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 0.1) << s.transpose();
  }
}

TEST(ProxyReader, DeleteVertsRangesOfARealFile) {
  // male_casualsuit01.mhclo: "delete_verts / 1355 - 1388 1393 - 1394 1402 1404 - 1453 ... 18002 -
  // 19149".
  const ProxyFit fit =
      read_proxy(makehuman_dir() / "clothes/male_casualsuit01/male_casualsuit01.mhclo");
  const auto& d = fit.delete_verts;
  EXPECT_TRUE(std::is_sorted(d.begin(), d.end()));
  const auto has = [&](int v) { return std::binary_search(d.begin(), d.end(), v); };
  for (int v : {1355, 1370, 1388, 1393, 1394, 1402, 1404, 1453, 18002, 19149})
    EXPECT_TRUE(has(v)) << v;
  for (int v : {1354, 1389, 1392, 1395, 1403, 19150}) EXPECT_FALSE(has(v)) << v;
  EXPECT_EQ(fit.z_depth, 50);
}

TEST(ProxyReader, FitReproducesTheModellingBody) {
  const auto& model = shared_makehuman_model();
  // fedora was modelled on base.obj itself: the scale there is exactly 1 (den = the base
  // distance) and the fit reproduces the OBJ's own coordinates.
  const ProxyFit fedora = read_proxy(makehuman_dir() / "clothes/fedora01/fedora.mhclo");
  const Vertices& base = model.base_mesh().V;
  EXPECT_LT((proxy_scale(fedora, base) - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 1e-4);
  const Eigen::VectorXd err = (fit_proxy(fedora, base) - fedora.mesh.V).rowwise().norm();
  std::cout << "[ measured ] fedora fitted on base.obj vs fedora.obj: max " << err.maxCoeff() * 1e3
            << " mm\n";
  EXPECT_LT(err.maxCoeff(), 1e-4);
  // male_worksuit01 was modelled on MakeHuman's default human, which is our neutral body
  // (base + the ethnic young targets / 6): the scale there is 1 to its 4-decimal den.
  const ProxyFit work =
      read_proxy(makehuman_dir() / "clothes/male_worksuit01/male_worksuit01.mhclo");
  const Eigen::Vector3d s = proxy_scale(work, model.shape(ShapeParameters{}));
  EXPECT_LT((s - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 1e-4) << s.transpose();
  EXPECT_GT((proxy_scale(work, base) - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 0.01);
}

TEST(ProxyFit, IsHomogeneousInTheBodyUnits) {
  // Offsets (dm) and den (dm) are both scaled to metres, so s is unitless and fitting to a body
  // scaled by 10 (e.g. decimetres) gives the garment scaled by 10.
  const auto& model = shared_makehuman_model();
  const ProxyFit fit = read_proxy(makehuman_dir() / "clothes/shoes01/shoes01.mhclo");
  ShapeParameters p;
  p.macro.height = 0.8;
  const Vertices body = model.shape(p);
  const Vertices a = fit_proxy(fit, body);
  const Vertices b = fit_proxy(fit, 10.0 * body);
  EXPECT_LT((b - 10.0 * a).cwiseAbs().maxCoeff(), 1e-12);
  // Translating the body translates the garment, up to the rounding of the file's weights
  // (5 decimals: Σw − 1 is up to ~1e-5, times |t|).
  const Eigen::RowVector3d t(0.3, -1.0, 2.0);
  const Vertices c = fit_proxy(fit, body.rowwise() + t);
  const double wsum_err = (fit.weight.rowwise().sum().array() - 1.0).abs().maxCoeff();
  EXPECT_LE(((c.rowwise() - t) - a).rowwise().norm().maxCoeff(), wsum_err * t.norm() + 1e-12);
  EXPECT_THROW(fit_proxy(fit, body.topRows(13380)), InvalidInput);
}

struct DistanceStats {
  double inside_p01;  // 1st percentile of the signed distance (m; negative = inside)
  double far_p99;     // 99th percentile of the unsigned distance (m)
  double mean_abs;
};

DistanceStats garment_vs_body(const ProxyFit& fit, const Vertices& body_all,
                              const Faces& body_faces) {
  Mesh body;
  body.V = body_all.topRows(kMakeHumanBodyVertexCount);
  body.F = body_faces;
  std::vector<double> sd, ud;
  testing::body_distances(body, fit_proxy(fit, body_all), &sd, &ud);
  double mean_abs = 0;
  for (double d : sd) mean_abs += std::abs(d) / static_cast<double>(sd.size());
  return {testing::quantile(sd, 0.01), testing::quantile(ud, 0.99), mean_abs};
}

TEST(ProxyFit, ClothesLieOnOrOutsideTheBodyForSeveralSubjects) {
  // Each garment on subjects of the gender it was made for (shoes03 on everybody): the two
  // default bodies, three chosen extremes and six sampled subjects. A garment lies at most a few
  // mm inside the body for 99 % of its vertices (1 % quantile of the signed distance ≥ −6 mm) and
  // within a few cm of it (99 % quantile of the distance ≤ 6 cm), so a dressed scan stays a
  // scan of the body under clothing.
  const auto& model = shared_makehuman_model();
  std::vector<ShapeParameters> subjects(5);
  subjects[0].macro.gender = 0.0;
  subjects[1].macro.gender = 1.0;
  subjects[2].macro.gender = 1.0;
  subjects[2].macro.weight = 0.8;
  subjects[2].macro.height = 0.65;
  subjects[3].macro.gender = 0.0;  // a heavy, short, older woman
  subjects[3].macro.weight = 0.75;
  subjects[3].macro.height = 0.4;
  subjects[3].macro.age = 0.7;
  subjects[4].macro.gender = 0.05;  // a slim, tall, muscular woman
  subjects[4].macro.weight = 0.3;
  subjects[4].macro.height = 0.6;
  subjects[4].macro.muscle = 0.7;
  for (const auto& s : sample_population(6, 99, model)) subjects.push_back(s);
  struct Item {
    const char* file;
    int gender;  // 0 female, 1 male, −1 both
  };
  for (const Item item : {Item{"female_casualsuit01/female_casualsuit01.mhclo", 0},
                          Item{"female_sportsuit01/female_sportsuit01.mhclo", 0},
                          Item{"male_casualsuit01/male_casualsuit01.mhclo", 1},
                          Item{"male_casualsuit02/male_casualsuit02.mhclo", 1},
                          Item{"male_worksuit01/male_worksuit01.mhclo", 1},
                          Item{"shoes03/shoes03.mhclo", -1}, Item{"shoes02/shoes02.mhclo", 1}}) {
    const ProxyFit fit = read_proxy(makehuman_dir() / "clothes" / item.file);
    int tested = 0;
    for (size_t k = 0; k < subjects.size(); ++k) {
      const int g = subjects[k].macro.gender > 0.5 ? 1 : 0;
      if (item.gender >= 0 && g != item.gender) continue;
      ++tested;
      const DistanceStats d = garment_vs_body(fit, model.shape(subjects[k]), model.body_faces());
      std::cout << "[ measured ] " << fit.name << " subject " << k << ": 1% signed distance "
                << d.inside_p01 * 1000 << " mm, 99% distance " << d.far_p99 * 1000
                << " mm, mean |d| " << d.mean_abs * 1000 << " mm\n";
      EXPECT_GT(d.inside_p01, -0.006) << fit.name << " subject " << k;
      EXPECT_LT(d.far_p99, 0.06) << fit.name << " subject " << k;
    }
    EXPECT_GE(tested, 3) << fit.name;
  }
}

TEST(ProxyFit, ShoesModelledOnTheMaleFootSinkIntoFemaleFeetAtTheInsole) {
  // shoes01 was modelled on the male default (its scale is 1.01 there, 0.81–1.19 on the female
  // default): on female feet its insole (inner sole surface, invisible from outside) lies up
  // to ~2 cm inside the foot for ~2 % of its vertices, while 95 % stay within 3 mm of outside.
  // This pins that behaviour of the asset; the generator should prefer shoes03 for women.
  const auto& model = shared_makehuman_model();
  const ProxyFit fit = read_proxy(makehuman_dir() / "clothes/shoes01/shoes01.mhclo");
  for (const double gender : {0.0, 1.0}) {
    ShapeParameters p;
    p.macro.gender = gender;
    Mesh body;
    const Vertices all = model.shape(p);
    body.V = all.topRows(kMakeHumanBodyVertexCount);
    body.F = model.body_faces();
    std::vector<double> sd, ud;
    testing::body_distances(body, fit_proxy(fit, all), &sd, &ud);
    const double q01 = testing::quantile(sd, 0.01), q05 = testing::quantile(sd, 0.05);
    std::cout << "[ measured ] shoes01 gender " << gender << ": 1% signed " << q01 * 1000
              << " mm, 5% signed " << q05 * 1000 << " mm\n";
    EXPECT_GT(q05, -0.003);
    if (gender > 0.5) EXPECT_GT(q01, -0.006);
  }
}

TEST(ProxyFit, ProxiesLieOnTheNeutralBody) {
  const auto& model = shared_makehuman_model();
  const Vertices body = model.shape(ShapeParameters{});
  for (const char* item :
       {"female1605/female1605.proxy", "male1591/male1591.proxy", "proxy741/proxy741.proxy"}) {
    const ProxyFit fit = read_proxy(makehuman_dir() / "proxymeshes" / item);
    const DistanceStats d = garment_vs_body(fit, body, model.body_faces());
    std::cout << "[ measured ] proxy " << fit.name << ": 1% signed " << d.inside_p01 * 1000
              << " mm, 99% distance " << d.far_p99 * 1000 << " mm, mean |d| " << d.mean_abs * 1000
              << " mm\n";
    EXPECT_LT(d.mean_abs, 0.005);
    EXPECT_LT(d.far_p99, 0.02);
  }
}

TEST(ProxyWeights, InterpolatedWeightsBlendAndRenormalise) {
  TinyProxy t("4\n0 1 2 0.25 0.25 0.5 1 2 3\n1 2 3 1.2 -0.1 -0.1\n");
  const ProxyFit fit = read_proxy(t.file, 5);
  // 5 body vertices, 3 bones.
  std::vector<Eigen::Triplet<double>> tr = {{0, 0, 1.0}, {1, 0, 0.5}, {1, 1, 0.5}, {2, 2, 1.0},
                                            {3, 1, 1.0}, {4, 0, 0.3}, {4, 2, 0.7}};
  SkinWeights W(5, 3);
  W.setFromTriplets(tr.begin(), tr.end());
  const SkinWeights G = interpolate_weights(fit, W);
  ASSERT_EQ(G.rows(), 3);
  ASSERT_EQ(G.cols(), 3);
  const Eigen::MatrixXd D(G);
  // Single-index vertex: the body row exactly.
  EXPECT_TRUE(D.row(0).isApprox(Eigen::RowVector3d(0.3, 0, 0.7)));
  // 0.25 (1,0,0) + 0.25 (.5,.5,0) + 0.5 (0,0,1) = (0.375, 0.125, 0.5), already sums to 1.
  EXPECT_TRUE(D.row(1).isApprox(Eigen::RowVector3d(0.375, 0.125, 0.5)));
  // 1.2 (.5,.5,0) − 0.1 (0,0,1) − 0.1 (0,1,0) = (0.6, 0.5, −0.1): negative dropped, renormalised.
  EXPECT_TRUE(D.row(2).isApprox(Eigen::RowVector3d(0.6, 0.5, 0) / 1.1));
  SkinWeights short_w(3, 3);
  EXPECT_THROW(interpolate_weights(fit, short_w), InvalidInput);
}

TEST(ProxyWeights, RealGarmentRowsSumToOne) {
  // Random sparse weights on all 19158 base vertices: every garment row is a convex blend.
  const ProxyFit fit =
      read_proxy(makehuman_dir() / "clothes/male_worksuit01/male_worksuit01.mhclo");
  std::mt19937_64 rng(5);
  std::vector<Eigen::Triplet<double>> tr;
  for (int v = 0; v < kMakeHumanVertexCount; ++v) {
    const int a = static_cast<int>(rng() % 17), b = static_cast<int>(rng() % 17);
    const double w = static_cast<double>(rng() % 1000) / 1000.0;
    tr.emplace_back(v, a, w);
    tr.emplace_back(v, b, 1.0 - w);  // a == b sums to 1 as well
  }
  SkinWeights W(kMakeHumanVertexCount, 17);
  W.setFromTriplets(tr.begin(), tr.end());
  const SkinWeights G = interpolate_weights(fit, W);
  EXPECT_EQ(G.rows(), fit.ref.rows());
  for (Eigen::Index i = 0; i < G.rows(); ++i) {
    double sum = 0;
    for (SkinWeights::InnerIterator it(G, i); it; ++it) {
      EXPECT_GT(it.value(), 0.0);
      EXPECT_LE(it.value(), 1.0 + 1e-12);
      sum += it.value();
    }
    ASSERT_NEAR(sum, 1.0, 1e-12) << "row " << i;
  }
}

}  // namespace
}  // namespace bodyshape
