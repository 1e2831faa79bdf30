// The Python module `bodyshape` (docs/PYTHON.md): numpy arrays in and out, vertices (n, 3)
// float64 in metres, faces (m, 3) int32. The library's exceptions become Python ones with the
// same messages: InvalidInput → ValueError, IOError (and filesystem errors) → OSError, any other
// bodyshape::Error → RuntimeError. Long computations (fitting, training, generating data) release
// the GIL.
#include <pybind11/pybind11.h>

#include <filesystem>
#include <string>

#include "bindings.h"
#include "bodyshape/core/error.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/skeleton/skeleton.h"

namespace pyb = pybind11;

PYBIND11_MODULE(bodyshape, m) {
  m.doc() =
      "Body shape and posture of a dressed person from 3D scans (Wuhrer et al. 2014).\n\n"
      "Arrays: vertices V are (n, 3) float64 in metres (a model's bodies Y up, facing +Z; "
      "scans in any orientation), faces F are "
      "(m, 3) int32 vertex indices of counter-clockwise triangles. Landmarks are dicts "
      "name -> (3,) float64 (metres) over LANDMARK_NAMES. Errors: ValueError for bad input, "
      "OSError for files that cannot be read or written, with the library's messages. "
      "See docs/PYTHON.md.";
  m.attr("__version__") = BODYSHAPE_VERSION;
  // Every docstring starts with the function's signature in Python terms (keyword defaults,
  // "-> (V, F)"); pybind11's generated one would repeat it with C++ types.
  pyb::options options;
  options.disable_function_signatures();

  pyb::tuple landmarks(bodyshape::kNumLandmarks);
  for (size_t k = 0; k < bodyshape::kLandmarkNames.size(); ++k)
    landmarks[k] = std::string(bodyshape::kLandmarkNames[k]);
  m.attr("LANDMARK_NAMES") = landmarks;
  pyb::tuple joints(bodyshape::kNumJoints);
  for (size_t k = 0; k < bodyshape::kJointNames.size(); ++k)
    joints[k] = std::string(bodyshape::kJointNames[k]);
  m.attr("JOINT_NAMES") = joints;
  pyb::tuple bones(bodyshape::kNumBones);
  for (size_t k = 0; k < bodyshape::kBoneNames.size(); ++k)
    bones[k] = std::string(bodyshape::kBoneNames[k]);
  m.attr("BONE_NAMES") = bones;

  // Most derived first: IOError and InvalidInput are both bodyshape::Error.
  pyb::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const bodyshape::IOError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const bodyshape::InvalidInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const bodyshape::Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    } catch (const std::filesystem::filesystem_error& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });

  bodyshape::py::bind_mesh(m);
  bodyshape::py::bind_model(m);
  bodyshape::py::bind_fit(m);
  bodyshape::py::bind_synth(m);
}
