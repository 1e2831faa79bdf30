// The trained model (docs/MODEL.md) from Python: Model.load / save and its arrays, measure(),
// and producing one: synth_database() and train(), both with the GIL released.
#include <pybind11/functional.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <optional>

#include "bindings.h"
#include "bodyshape/core/error.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/model/model.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/train/train.h"
#include "convert.h"

namespace bodyshape::py {

namespace {

std::filesystem::path find_assets(const std::optional<std::filesystem::path>& dir) {
  AssetsOptions ao;
  if (dir) ao.dir = *dir;
  return assets_dir(ao);
}

}  // namespace

void bind_model(pyb::module_& m) {
  pyb::class_<Model>(m, "Model",
                     "A trained model (docs/MODEL.md): the rigged template, joint regressor, "
                     "posture-invariant shape space, landmark model and measurement template. "
                     "Load one with Model.load(path) or make one with train(). Every array "
                     "property returns a copy.")
      .def_static(
          "load", [](const std::filesystem::path& path) { return read_model(path); },
          pyb::arg("path"),
          "Model.load(path) -> Model\n\n"
          "Reads a model file written by `bodyshape train` or Model.save.\n"
          "Raises OSError '<path>: <problem>' for a missing, truncated or inconsistent file or "
          "another format version.")
      .def(
          "save",
          [](const Model& self, const std::filesystem::path& path) { write_model(self, path); },
          pyb::arg("path"),
          "save(path) -> None\n\nWrites the model file (.npz) atomically; Model.load reads it "
          "back exactly.")
      .def_property_readonly(
          "topology", [](const Model& self) { return self.topology; },
          "Topology of the template: 'full' (the hm08 body) or 'proxy:NAME'.")
      .def_property_readonly(
          "num_vertices", [](const Model& self) { return self.num_vertices(); },
          "n, the template's vertex count.")
      .def_property_readonly(
          "template", [](const Model& self) { return vertices_to_numpy(self.rigged.V); },
          "(n, 3) float64, metres: the mean body in the standard posture (the rigged template "
          "T).")
      .def_property_readonly(
          "faces", [](const Model& self) { return faces_to_numpy(self.rigged.F); },
          "(m, 3) int32: the template's triangles (every body the model gives shares them).")
      .def_property_readonly(
          "landmark_vertices",
          [](const Model& self) {
            pyb::array_t<int> a(kNumLandmarks);
            for (int k = 0; k < kNumLandmarks; ++k)
              a.mutable_at(k) = self.rigged.landmark_vertex[size_t(k)];
            return a;
          },
          "(14,) int32: the template vertex of each landmark, in LANDMARK_NAMES order "
          "(template[landmark_vertices] are the template's landmarks).")
      .def_property_readonly(
          "joints", [](const Model& self) { return matrix_to_numpy(self.rigged.skeleton.joints); },
          "(18, 3) float64, metres: the template's rest joints, in JOINT_NAMES order.")
      .def_property_readonly(
          "skinning_weights",
          [](const Model& self) { return matrix_to_numpy(Eigen::MatrixXd(self.rigged.weights)); },
          "(n, 17) float64: linear blend skinning weights, columns in BONE_NAMES order, rows "
          "sum to 1.")
      .def_property_readonly(
          "shape_components",
          [](const Model& self) { return matrix_to_numpy(self.shape_space.components); },
          "(3n + 1, c) float64: the c orthonormal principal directions of the posture-"
          "invariant shape space (paper §4.2), over feature vectors [Laplace coordinates "
          "(3n, metres), w * scale s].")
      .def_property_readonly(
          "shape_mean", [](const Model& self) { return vector_to_numpy(self.shape_space.mean); },
          "(3n + 1,) float64: the mean feature vector of the shape space.")
      .def_property_readonly(
          "shape_variances",
          [](const Model& self) { return vector_to_numpy(self.shape_space.variances); },
          "(c,) float64: the variance of each component's coefficient, descending.")
      .def(
          "describe", [](const Model& self) { return describe_model(self); },
          "describe() -> str\n\nWhat `bodyshape inspect` prints about the model.")
      .def(
          "info", [](const Model& self) { return json_to_python(describe_model_json(self)); },
          "info() -> dict\n\nWhat `bodyshape inspect --json` prints: sizes, components, "
          "variance, landmarks, joints, training provenance.")
      .def("__repr__", [](const Model& self) {
        return "<bodyshape.Model topology=" + self.topology +
               " vertices=" + std::to_string(self.num_vertices()) +
               " components=" + std::to_string(self.shape_space.num_components()) + ">";
      });

  m.def(
      "measure",
      [](const Model& model, const pyb::object& V) {
        const Vertices body = vertices_from_python(V, "V");
        if (body.rows() != model.num_vertices())
          throw InvalidInput("V: " + std::to_string(body.rows()) +
                             " vertices, but the model's topology has " +
                             std::to_string(model.num_vertices()));
        return measurements_to_python(measure_standard_posture(body, model.measurement));
      },
      pyb::arg("model"), pyb::arg("V"),
      "measure(model, V) -> dict\n\n"
      "Height and chest, waist and hip circumferences (DESIGN §10) of a body in the model's "
      "topology standing in the standard posture (Y up), as `bodyshape measure` and the fit "
      "measure it.\n\n"
      "V: (n, 3) float64, metres, n = model.num_vertices.\n"
      "Returns {'height', 'chest', 'waist', 'hip'} in metres.\n"
      "Raises ValueError naming V for a wrong shape or vertex count, or a section with no "
      "torso.");

  m.def(
      "synth_database",
      [](const std::filesystem::path& out, int subjects, int postures, std::uint64_t seed,
         const std::string& resolution, double random_fraction,
         const std::optional<std::filesystem::path>& assets) {
        DatabaseOptions o;
        o.out = out;
        o.subjects = subjects;
        o.postures = postures;
        o.seed = seed;
        o.resolution = resolution;
        o.random_posture_fraction = random_fraction;
        DatabaseResult r;
        {
          pyb::gil_scoped_release release;
          const BodyFactory factory(find_assets(assets));
          r = generate_database(factory, o);
        }
        pyb::dict d;
        d["dir"] = out.string();
        d["subjects"] = r.subjects;
        d["meshes"] = r.meshes;
        d["num_vertices"] = r.num_vertices;
        d["num_faces"] = r.num_faces;
        d["seconds"] = r.seconds;
        d["summary"] = r.summary();
        return d;
      },
      pyb::arg("out"), pyb::kw_only(), pyb::arg("subjects") = 8, pyb::arg("postures") = 3,
      pyb::arg("seed") = 1, pyb::arg("resolution") = "proxy:female1605",
      pyb::arg("random_fraction") = 0.5, pyb::arg("assets") = pyb::none(),
      "synth_database(out, *, subjects=8, postures=3, seed=1, resolution='proxy:female1605', "
      "random_fraction=0.5, assets=None) -> dict\n\n"
      "Generates a registered training database from the MakeHuman assets, as `bodyshape "
      "synth database` (docs/DATABASE.md): `subjects` generated people in `postures` postures "
      "each (the standard one included; 0 = the paper-like schedule), one topology ('full', "
      "the hm08 body with 13380 vertices, or 'proxy:NAME').\n"
      "assets: MakeHuman assets folder (None: the search of `bodyshape assets`).\n"
      "Returns {'dir', 'subjects', 'meshes', 'num_vertices', 'num_faces', 'seconds', "
      "'summary'}. Deterministic for a seed. Releases the GIL.");

  m.def(
      "train",
      [](const std::filesystem::path& database, const std::optional<double>& variance,
         const std::string& weights, const std::optional<std::string>& subjects,
         const std::optional<int>& canonical_landmarks,
         const std::optional<std::filesystem::path>& assets) {
        TrainOptions o;
        if (variance) {
          if (!(*variance > 0 && *variance <= 1))
            throw InvalidInput("variance: must be in (0, 1], not " + std::to_string(*variance));
          o.variance_kept = *variance;
        }
        o.weights = parse_weights_method(weights);
        if (subjects) o.subjects = parse_subject_list(*subjects);
        if (canonical_landmarks) {
          if (*canonical_landmarks < 4)
            throw InvalidInput("canonical_landmarks: must be at least 4, not " +
                               std::to_string(*canonical_landmarks));
          o.landmark.canonical_landmarks = *canonical_landmarks;
        }
        if (assets) o.assets_dir = *assets;
        pyb::gil_scoped_release release;
        const Database db = read_database(database);
        return train_model(db, o).model;
      },
      pyb::arg("database"), pyb::kw_only(), pyb::arg("variance") = pyb::none(),
      pyb::arg("weights") = "assets", pyb::arg("subjects") = pyb::none(),
      pyb::arg("canonical_landmarks") = pyb::none(), pyb::arg("assets") = pyb::none(),
      "train(database, *, variance=None, weights='assets', subjects=None, "
      "canonical_landmarks=None, assets=None) -> Model\n\n"
      "Trains the whole model on a database folder (database.json, e.g. from "
      "synth_database), as `bodyshape train` (docs/MODEL.md).\n"
      "variance: fraction of the shape variance kept, in (0, 1] (None: 0.985, DESIGN §5).\n"
      "weights: 'assets' or 'bone-heat' skinning weights.\n"
      "subjects: training subjects, e.g. '0-9,12' (None: all).\n"
      "canonical_landmarks: farthest-point sources of the landmark model's canonical forms "
      "(None: 50, as prediction uses on a scan; at least 4).\n"
      "Raises ValueError for bad options, OSError for an unreadable database. Releases the "
      "GIL.");
}

}  // namespace bodyshape::py
