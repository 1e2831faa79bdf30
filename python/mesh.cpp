// Mesh and landmark files: read_mesh / write_mesh (OBJ, PLY) and read_landmarks /
// write_landmarks (docs/LANDMARKS.md), numpy arrays in and out.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bindings.h"
#include "bodyshape/io/mesh_io.h"
#include "convert.h"

namespace bodyshape::py {

void bind_mesh(pyb::module_& m) {
  m.def(
      "read_mesh",
      [](const std::filesystem::path& path, double scale) {
        MeshReadOptions o;
        o.scale = scale;
        return mesh_to_python(read_mesh(path, o));
      },
      pyb::arg("path"), pyb::arg("scale") = 1.0,
      "read_mesh(path, scale=1.0) -> (V, F)\n\n"
      "Reads an OBJ or PLY file (by extension; quads are split into two triangles, the vertex "
      "order is kept).\n\n"
      "path: str or os.PathLike.\n"
      "scale: every coordinate is multiplied by it (0.1 for MakeHuman's decimetres).\n"
      "Returns V, (n, 3) float64 (metres after scaling), and F, (m, 3) int32.\n"
      "Raises OSError '<path>:<line>: <problem>' for a missing, malformed or truncated file, "
      "ValueError for a bad scale.");
  m.def(
      "write_mesh",
      [](const std::filesystem::path& path, const pyb::object& V, const pyb::object& F) {
        Mesh mesh;
        mesh.V = vertices_from_python(V, "V");
        mesh.F = faces_from_python(F, mesh.V.rows(), "F");
        write_mesh(path, mesh);
      },
      pyb::arg("path"), pyb::arg("V"), pyb::arg("F"),
      "write_mesh(path, V, F) -> None\n\n"
      "Writes an OBJ or a binary PLY (by extension) atomically: a temporary file beside the "
      "target renamed over it. Both round-trip bit-exactly through read_mesh.\n\n"
      "V: (n, 3) real array, metres. F: (m, 3) integer array of indices into V.\n"
      "Raises ValueError naming V or F for a wrong shape, dtype, non-finite value or an index "
      "out of range (before any file is touched), OSError for an unknown extension or a file "
      "that cannot be written.");
  m.def(
      "read_landmarks",
      [](const std::filesystem::path& path) {
        pyb::list sets;
        for (const LandmarkPositions& p : read_landmarks(path)) sets.append(landmarks_to_python(p));
        return sets;
      },
      pyb::arg("path"),
      "read_landmarks(path) -> list of dict\n\n"
      "Reads a landmark file (docs/LANDMARKS.md): one dict per scan, name -> (3,) float64 in "
      "metres (files in cm or mm are converted), keys in LANDMARK_NAMES order.\n"
      "Raises OSError '<path>: <problem>' naming the key for a missing or malformed file.");
  m.def(
      "write_landmarks",
      [](const std::filesystem::path& path, const pyb::object& landmarks) {
        write_landmarks(path, landmark_sets_from_python(landmarks, "landmarks"));
      },
      pyb::arg("path"), pyb::arg("landmarks"),
      "write_landmarks(path, landmarks) -> None\n\n"
      "Writes a landmark file (docs/LANDMARKS.md, units m) that `bodyshape fit` reads.\n\n"
      "landmarks: one set (dict name -> (3,) or a (14, 3) array, metres) or a list of sets, "
      "one per scan.\n"
      "Raises ValueError naming the set and landmark for a missing, unknown or non-finite one.");
}

}  // namespace bodyshape::py
