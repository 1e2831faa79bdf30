// The S-SCAPE baseline's model file (DESIGN §7): exact round trip, corrupt files and the other
// kind of model file rejected.
#include "bodyshape/model/sscape_model.h"

#include <gtest/gtest.h>

#include <fstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/npz.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::proxy_test_model;
using testing::proxy_test_sscape_model;
using testing::TempDir;

using testing::dense;

template <class Read>
std::string read_error(const std::filesystem::path& p, Read read) {
  try {
    (void)read(p);
  } catch (const IOError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an IOError: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << p << " was accepted";
  return {};
}

void rewrite(const std::filesystem::path& from, const std::filesystem::path& to,
             const std::string& drop, const std::string& meta = {}) {
  const NpzReader r(from);
  NpzWriter w;
  for (const std::string& name : r.array_names())
    if (name != drop) w.add_raw(name, r.array(name));
  w.add_text("meta.json", meta.empty() ? r.text("meta.json") : meta);
  w.write(to);
}

TEST(SscapeModelFile, RoundTripIsExact) {
  const SscapeModelFile& m = proxy_test_sscape_model();
  const TempDir t;
  write_sscape_model(m, t / "s.npz");
  const SscapeModelFile r = read_sscape_model(t / "s.npz");
  EXPECT_EQ(r.topology, m.topology);
  EXPECT_EQ(r.sscape.rigged.V, m.sscape.rigged.V);
  EXPECT_EQ(r.sscape.rigged.F, m.sscape.rigged.F);
  EXPECT_EQ(r.sscape.rigged.skeleton.joints, m.sscape.rigged.skeleton.joints);
  EXPECT_EQ(dense(r.sscape.rigged.weights), dense(m.sscape.rigged.weights));
  EXPECT_EQ(r.sscape.rigged.landmark_vertex, m.sscape.rigged.landmark_vertex);
  EXPECT_EQ(dense(r.sscape.joint_regressor.weights), dense(m.sscape.joint_regressor.weights));
  EXPECT_EQ(r.sscape.mean, m.sscape.mean);
  EXPECT_EQ(r.sscape.components, m.sscape.components);
  EXPECT_EQ(r.sscape.variances, m.sscape.variances);
  EXPECT_EQ(r.sscape.total_variance, m.sscape.total_variance);
  EXPECT_EQ(r.sscape.num_samples, m.sscape.num_samples);
  EXPECT_EQ(r.measurement.faces, m.measurement.faces);
  EXPECT_EQ(r.measurement.torso_faces, m.measurement.torso_faces);
  EXPECT_EQ(r.measurement.chest, m.measurement.chest);
  EXPECT_EQ(r.measurement.waist, m.measurement.waist);
  EXPECT_EQ(r.measurement.hip, m.measurement.hip);
  EXPECT_EQ(r.training, m.training);
  // The same body from the same coefficients.
  const Eigen::VectorXd c = 0.5 * m.sscape.variances.cwiseSqrt();
  EXPECT_EQ(r.sscape.shape(c), m.sscape.shape(c));
}

TEST(SscapeModelFile, CorruptAndMismatchedKindsAreRejected) {
  const TempDir t;
  write_sscape_model(proxy_test_sscape_model(), t / "s.npz");
  write_model(proxy_test_model(), t / "m.npz");
  const auto sscape = [](const std::filesystem::path& p) { return read_sscape_model(p); };
  const auto ours = [](const std::filesystem::path& p) { return read_model(p); };
  // Each kind read as the other: the message names the file and what it is.
  std::string e = read_error(t / "s.npz", ours);
  EXPECT_NE(e.find("s.npz"), std::string::npos) << e;
  EXPECT_NE(e.find("S-SCAPE baseline model file"), std::string::npos) << e;
  e = read_error(t / "m.npz", sscape);
  EXPECT_NE(e.find("m.npz"), std::string::npos) << e;
  EXPECT_NE(e.find("main method"), std::string::npos) << e;
  EXPECT_EQ(model_file_format(t / "s.npz"), kSscapeModelFormatName);
  EXPECT_EQ(model_file_format(t / "m.npz"), kModelFormatName);
  // Another version, a missing array, a bad count, truncation, not a zip.
  const NpzReader r(t / "s.npz");
  nlohmann::json meta = nlohmann::json::parse(r.text("meta.json"));
  const int other = SscapeModelFile::kFormatVersion + 1;
  meta["version"] = other;
  rewrite(t / "s.npz", t / "v2.npz", "", meta.dump());
  EXPECT_NE(read_error(t / "v2.npz", sscape).find("version " + std::to_string(other)),
            std::string::npos);
  meta["version"] = SscapeModelFile::kFormatVersion;
  meta["num_components"] = 999;
  rewrite(t / "s.npz", t / "count.npz", "", meta.dump());
  EXPECT_NE(read_error(t / "count.npz", sscape).find("num_components"), std::string::npos);
  rewrite(t / "s.npz", t / "missing.npz", "sscape_variances");
  EXPECT_NE(read_error(t / "missing.npz", sscape).find("sscape_variances"), std::string::npos);
  rewrite(t / "s.npz", t / "nomeas.npz", "measurement_levels");
  EXPECT_NE(read_error(t / "nomeas.npz", sscape).find("measurement_levels"), std::string::npos);
  const std::string bytes = read_text_file(t / "s.npz");
  std::ofstream(t / "cut.npz", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_NE(read_error(t / "cut.npz", sscape).find("cut.npz"), std::string::npos);
  std::ofstream(t / "junk.npz") << "junk";
  EXPECT_NE(read_error(t / "junk.npz", sscape).find("junk.npz"), std::string::npos);
  // The untouched copy reads (the rewrite itself is faithful).
  rewrite(t / "s.npz", t / "same.npz", "");
  EXPECT_NO_THROW(read_sscape_model(t / "same.npz"));
}

}  // namespace
}  // namespace bodyshape
