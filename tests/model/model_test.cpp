#include "bodyshape/model/model.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/npz.h"
#include "test_util.h"
#include "train/train_fixtures.h"

namespace bodyshape {
namespace {

using Fixture = testing::SmallTrainedModel;

const Fixture& fixture() {
  return testing::small_trained_model();
}

using testing::dense;

void expect_gaussians_equal(const Gaussian& a, const Gaussian& b) {
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.covariance, b.covariance);
  EXPECT_EQ(a.precision, b.precision);
  EXPECT_EQ(a.log_det, b.log_det);
}

// Rewrites a model file with one array replaced (or removed, if `replacement` is null) and/or a
// changed meta.json, to make precisely corrupt files.
void rewrite(const std::filesystem::path& from, const std::filesystem::path& to,
             const std::string& array, const NpyArray* replacement,
             const std::string& meta_override = {}) {
  const NpzReader r(from);
  NpzWriter w;
  for (const std::string& name : r.array_names()) {
    if (name == array) {
      if (replacement) w.add_raw(name, *replacement);
    } else {
      w.add_raw(name, r.array(name));
    }
  }
  w.add_text("meta.json", meta_override.empty() ? r.text("meta.json") : meta_override);
  w.write(to);
}

std::string read_error(const std::filesystem::path& p) {
  try {
    (void)read_model(p);
  } catch (const IOError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an IOError: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << p << " was accepted";
  return {};
}

TEST(Model, RoundTripIsExact) {
  const Fixture& f = fixture();
  const Model& a = f.trained.model;
  const Model b = read_model(f.model_file);
  EXPECT_EQ(a.topology, b.topology);
  EXPECT_EQ(a.rigged.V, b.rigged.V);
  EXPECT_EQ(a.rigged.F, b.rigged.F);
  EXPECT_EQ(a.rigged.skeleton.joints, b.rigged.skeleton.joints);
  EXPECT_EQ(dense(a.rigged.weights), dense(b.rigged.weights));
  EXPECT_EQ(a.rigged.landmark_vertex, b.rigged.landmark_vertex);
  EXPECT_EQ(dense(a.joint_regressor.weights), dense(b.joint_regressor.weights));
  EXPECT_EQ(a.first_neighbor, b.first_neighbor);
  EXPECT_EQ(a.shape_space.mean, b.shape_space.mean);
  EXPECT_EQ(a.shape_space.components, b.shape_space.components);
  EXPECT_EQ(a.shape_space.variances, b.shape_space.variances);
  EXPECT_EQ(a.shape_space.scale_weight, b.shape_space.scale_weight);
  EXPECT_EQ(a.shape_space.total_variance, b.shape_space.total_variance);
  EXPECT_EQ(a.shape_space.num_samples, b.shape_space.num_samples);
  EXPECT_EQ(a.landmark_model.radii, b.landmark_model.radii);
  for (int k = 0; k < kNumLandmarks; ++k)
    expect_gaussians_equal(a.landmark_model.node[size_t(k)], b.landmark_model.node[size_t(k)]);
  for (int e = 0; e < kNumLandmarks - 1; ++e)
    expect_gaussians_equal(a.landmark_model.edge[size_t(e)], b.landmark_model.edge[size_t(e)]);
  EXPECT_EQ(a.landmark_model.reference, b.landmark_model.reference);
  EXPECT_EQ(a.measurement.faces, b.measurement.faces);
  EXPECT_EQ(a.measurement.torso_faces, b.measurement.torso_faces);
  EXPECT_EQ(a.measurement.chest, b.measurement.chest);
  EXPECT_EQ(a.measurement.waist, b.measurement.waist);
  EXPECT_EQ(a.measurement.hip, b.measurement.hip);
  EXPECT_EQ(a.training, b.training);
  // Writing the read model again gives the same members byte for byte.
  testing::TempDir t;
  write_model(b, t / "again.npz");
  const NpzReader r1(f.model_file), r2(t / "again.npz");
  ASSERT_EQ(r1.array_names(), r2.array_names());
  for (const std::string& name : r1.array_names()) {
    EXPECT_EQ(r1.array(name).dtype, r2.array(name).dtype) << name;
    EXPECT_EQ(r1.array(name).shape, r2.array(name).shape) << name;
    EXPECT_EQ(r1.array(name).data, r2.array(name).data) << name;
  }
  EXPECT_EQ(r1.text("meta.json"), r2.text("meta.json"));
  // The stored first neighbours rebuild the topology the space was trained in.
  const LaplaceTopology topo = b.laplace_topology();
  EXPECT_EQ(topo.first_neighbor(), LaplaceTopology(b.rigged.F, b.rigged.V).first_neighbor());
}

TEST(Model, NumpyReadsTheDocumentedArrays) {
  // docs/MODEL.md's promise: numpy alone opens the file, every array of meta.json's list is
  // there with its shape and dtype, and the documented relations hold (joints = regressor · V,
  // weight rows sum to 1, variances / total = explained variance).
  if (std::system("/usr/bin/python3 -c 'import numpy' 2>/dev/null") != 0)
    GTEST_SKIP() << "python3-numpy is not installed (scripts/install-deps.sh installs it)";
  const Fixture& f = fixture();
  testing::TempDir t;
  const std::string script = R"(
import json, sys, zipfile
import numpy as np
p = sys.argv[1]
m = np.load(p)
meta = json.loads(zipfile.ZipFile(p).read("meta.json"))
assert meta["format"] == "bodyshape-model" and meta["version"] == 2
assert sorted(meta["arrays"]) == sorted(k for k in m.files if k != "meta.json")
for k, v in meta["arrays"].items():
    assert list(m[k].shape) == v["shape"] and m[k].dtype.str == v["dtype"], k
V = m["template_V"]
assert np.abs(m["joint_regressor"] @ V - m["template_joints"]).max() < 1e-12
assert np.abs(m["skin_weights"].sum(1) - 1).max() < 1e-9
ev = m["shape_variances"].sum() / m["shape_total_variance"][0]
assert abs(ev - meta["training"]["explained_variance"]) < 1e-12
assert m["shape_mean"].shape == (3 * V.shape[0] + 1,)
)";
  std::ofstream(t / "check.py") << script;
  const std::string cmd =
      "/usr/bin/python3 " + (t / "check.py").string() + " " + f.model_file.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

TEST(Model, CorruptFilesFailCleanly) {
  const Fixture& f = fixture();
  testing::TempDir t;
  const std::string bytes = read_text_file(f.model_file);
  auto write_bytes = [&](const std::string& name, const std::string& content) {
    const auto p = t / name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  };
  // Not a zip, missing, truncated.
  EXPECT_NE(read_error(write_bytes("text.npz", "this is not a model\n")).find("text.npz"),
            std::string::npos);
  EXPECT_NE(read_error(t / "absent.npz").find("absent.npz"), std::string::npos);
  for (double frac : {0.1, 0.5, 0.9, 0.999}) {
    const auto p =
        write_bytes("truncated.npz", bytes.substr(0, size_t(frac * double(bytes.size()))));
    EXPECT_NE(read_error(p).find("truncated.npz"), std::string::npos) << frac;
  }
  // Flipped bytes inside the compressed data (deflate error or CRC mismatch).
  for (double frac : {0.2, 0.4, 0.6}) {
    std::string b = bytes;
    for (size_t i = 0; i < 8; ++i) b[size_t(frac * double(b.size())) + i] ^= char(0x5a);
    read_error(write_bytes("flipped.npz", b));
  }
  // A missing array, named.
  rewrite(f.model_file, t / "missing.npz", "shape_variances", nullptr);
  EXPECT_NE(read_error(t / "missing.npz").find("shape_variances"), std::string::npos);
  // Another format version, another format.
  const NpzReader r(f.model_file);
  nlohmann::json meta = nlohmann::json::parse(r.text("meta.json"));
  const int other = Model::kFormatVersion + 1;
  meta["version"] = other;
  rewrite(f.model_file, t / "v2.npz", "", nullptr, meta.dump());
  EXPECT_NE(read_error(t / "v2.npz").find("version " + std::to_string(other)), std::string::npos);
  meta["version"] = Model::kFormatVersion;
  meta["format"] = "something-else";
  rewrite(f.model_file, t / "other.npz", "", nullptr, meta.dump());
  EXPECT_NE(read_error(t / "other.npz").find("format"), std::string::npos);
  meta["format"] = kModelFormatName;
  meta["num_vertices"] = "many";
  rewrite(f.model_file, t / "badtype.npz", "", nullptr, meta.dump());
  EXPECT_NE(read_error(t / "badtype.npz").find("meta.json"), std::string::npos);
  rewrite(f.model_file, t / "badjson.npz", "", nullptr, "{not json");
  EXPECT_NE(read_error(t / "badjson.npz").find("meta.json"), std::string::npos);
  // Mismatched topology: weights with one row fewer than the template has vertices.
  NpyArray w = r.array("skin_weights");
  w.shape[0] -= 1;
  w.data.resize(w.data.size() - size_t(w.shape[1]) * sizeof(double));
  rewrite(f.model_file, t / "weights.npz", "skin_weights", &w);
  EXPECT_NE(read_error(t / "weights.npz").find("skin_weights"), std::string::npos);
  // A face index out of range.
  NpyArray faces = r.array("template_F");
  const int n = int(f.trained.model.num_vertices());
  std::memcpy(faces.data.data(), &n, sizeof n);
  rewrite(f.model_file, t / "faces.npz", "template_F", &faces);
  EXPECT_NE(read_error(t / "faces.npz").find("template_F"), std::string::npos);
  // A first neighbour that is not a neighbour (inconsistent topology).
  NpyArray fn = r.array("first_neighbor");
  const int self = 0;  // vertex 0 as its own first neighbour: not in its one-ring
  std::memcpy(fn.data.data(), &self, sizeof self);
  rewrite(f.model_file, t / "neighbor.npz", "first_neighbor", &fn);
  EXPECT_NE(read_error(t / "neighbor.npz").find("inconsistent"), std::string::npos);
  // A non-finite value, and a wrong dtype.
  NpyArray v = r.array("template_V");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(v.data.data() + 8, &nan, sizeof nan);
  rewrite(f.model_file, t / "nan.npz", "template_V", &v);
  EXPECT_NE(read_error(t / "nan.npz").find("non-finite"), std::string::npos);
  NpyArray fv = r.array("shape_variances");
  fv.dtype = "<i8";
  rewrite(f.model_file, t / "dtype.npz", "shape_variances", &fv);
  EXPECT_NE(read_error(t / "dtype.npz").find("dtype"), std::string::npos);
  // The untouched file still reads (the rewrite helper itself is faithful).
  rewrite(f.model_file, t / "same.npz", "", nullptr);
  EXPECT_NO_THROW(read_model(t / "same.npz"));
}

}  // namespace
}  // namespace bodyshape
