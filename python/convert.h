// Conversions between the library's plain data and Python objects for the module `bodyshape`:
// numpy arrays for vertices ((n, 3) float64, metres) and faces ((m, 3) int32), dicts for
// landmarks, postures, measurements and JSON. Every input check throws InvalidInput naming the
// argument, so that Python sees a ValueError that says which argument is wrong and how.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bodyshape/fit/pipeline.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skeleton.h"

namespace bodyshape::py {

namespace pyb = pybind11;

/// An (n, 3) float64 array (a copy) of V.
pyb::array_t<double> vertices_to_numpy(const Vertices& V);
/// An (m, 3) int32 array (a copy) of F.
pyb::array_t<int> faces_to_numpy(const Faces& F);
/// A (rows, cols) float64 array (a copy) of any dense matrix.
pyb::array_t<double> matrix_to_numpy(const Eigen::MatrixXd& M);
/// A 1-D float64 array (a copy).
pyb::array_t<double> vector_to_numpy(const Eigen::VectorXd& v);

/// Vertices from anything numpy turns into an (n, 3) array of real numbers; InvalidInput
/// "<name>: ..." for another shape, a non-numeric dtype or non-finite values.
Vertices vertices_from_python(const pyb::handle& obj, const std::string& name);
/// Faces from an (m, 3) array of integers (any integer dtype) with every index in
/// [0, num_vertices); InvalidInput "<name>: ..." otherwise (floats are refused, not truncated).
Faces faces_from_python(const pyb::handle& obj, Eigen::Index num_vertices, const std::string& name);
/// A mesh from a (V, F) pair (tuple or list).
Mesh mesh_from_python(const pyb::handle& obj, const std::string& name);
/// (V, F) as a tuple of numpy arrays.
pyb::tuple mesh_to_python(const Mesh& m);

/// {"head_top": array([x, y, z]), ...} in kLandmarkNames order.
pyb::dict landmarks_to_python(const LandmarkPositions& p);
/// A dict name → (3,) with exactly the 14 names, or a (14, 3) array in kLandmarkNames order.
LandmarkPositions landmarks_from_python(const pyb::handle& obj, const std::string& name);
/// One set (a dict or a (14, 3) array) or a list of sets, or a landmark file (str or
/// os.PathLike, docs/LANDMARKS.md). `file` receives the file's path when one was given.
std::vector<LandmarkPositions> landmark_sets_from_python(const pyb::handle& obj,
                                                         const std::string& name,
                                                         std::string* file = nullptr);

/// {"height": m, "chest": m, "waist": m, "hip": m}.
pyb::dict measurements_to_python(const Measurements& m);
/// {"root_rotation": (3,), "scale": float, "translation": (3,), "rotations": (17, 3),
///  "vector": (55,)}: axis-angle radians, metres; rotations in kBoneNames order.
pyb::dict posture_to_python(const Posture& p);
/// {"landmarks": s, "posture": s, "shape": s, "restriction": s, "total": s}.
pyb::dict seconds_to_python(const StageSeconds& s);

/// A JSON value as the Python object json.loads would give.
pyb::object json_to_python(const nlohmann::json& j);

/// Whether obj is a str or an os.PathLike (a file name rather than data).
bool is_path_like(const pyb::handle& obj);
/// The file name of a str or os.PathLike.
std::string path_string(const pyb::handle& obj);

}  // namespace bodyshape::py
