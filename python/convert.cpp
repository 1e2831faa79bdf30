#include "convert.h"

#include <cmath>
#include <cstring>
#include <set>

#include "bodyshape/core/error.h"

namespace bodyshape::py {

namespace {

std::string shape_text(const pyb::array& a) {
  std::string s = "(";
  for (pyb::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i) s += ", ";
    s += std::to_string(a.shape(i));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// The object as a numpy array without a copy where possible; InvalidInput if numpy cannot make
// one (a ragged list, a string).
pyb::array as_array(const pyb::handle& obj, const std::string& name) {
  try {
    return pyb::module_::import("numpy").attr("asarray")(obj).cast<pyb::array>();
  } catch (const pyb::error_already_set& e) {
    throw InvalidInput(name + ": not convertible to a numpy array (" + e.what() + ")");
  }
}

void require_n_by_3(const pyb::array& a, const std::string& name, const char* what) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InvalidInput(name + ": expected an (n, 3) array of " + what + ", got shape " +
                       shape_text(a));
}

char dtype_kind(const pyb::array& a) {
  return a.dtype().kind();
}

}  // namespace

pyb::array_t<double> vertices_to_numpy(const Vertices& V) {
  pyb::array_t<double> a({static_cast<pyb::ssize_t>(V.rows()), pyb::ssize_t{3}});
  if (V.size() > 0) std::memcpy(a.mutable_data(), V.data(), sizeof(double) * size_t(V.size()));
  return a;
}

pyb::array_t<int> faces_to_numpy(const Faces& F) {
  pyb::array_t<int> a({static_cast<pyb::ssize_t>(F.rows()), pyb::ssize_t{3}});
  if (F.size() > 0) std::memcpy(a.mutable_data(), F.data(), sizeof(int) * size_t(F.size()));
  return a;
}

pyb::array_t<double> matrix_to_numpy(const Eigen::MatrixXd& M) {
  pyb::array_t<double> a(
      {static_cast<pyb::ssize_t>(M.rows()), static_cast<pyb::ssize_t>(M.cols())});
  auto r = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) r(i, j) = M(i, j);
  return a;
}

pyb::array_t<double> vector_to_numpy(const Eigen::VectorXd& v) {
  pyb::array_t<double> a(static_cast<pyb::ssize_t>(v.size()));
  if (v.size() > 0) std::memcpy(a.mutable_data(), v.data(), sizeof(double) * size_t(v.size()));
  return a;
}

Vertices vertices_from_python(const pyb::handle& obj, const std::string& name) {
  const pyb::array a = as_array(obj, name);
  const char kind = dtype_kind(a);
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw InvalidInput(name + ": expected real numbers (metres), got dtype " +
                       pyb::str(a.dtype()).cast<std::string>());
  require_n_by_3(a, name, "vertex positions (metres)");
  const auto d = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(a);
  Vertices V(a.shape(0), 3);
  if (V.size() > 0) std::memcpy(V.data(), d.data(), sizeof(double) * size_t(V.size()));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (!V.row(i).allFinite())
      throw InvalidInput(name + ": vertex " + std::to_string(i) + " is not finite");
  return V;
}

Faces faces_from_python(const pyb::handle& obj, Eigen::Index num_vertices,
                        const std::string& name) {
  const pyb::array a = as_array(obj, name);
  const char kind = dtype_kind(a);
  if (kind != 'i' && kind != 'u' && !(a.size() == 0 && kind == 'f'))
    throw InvalidInput(name + ": expected integer vertex indices, got dtype " +
                       pyb::str(a.dtype()).cast<std::string>());
  if (!(a.ndim() == 1 && a.size() == 0)) require_n_by_3(a, name, "vertex indices");
  const auto d = pyb::array_t<long long, pyb::array::c_style | pyb::array::forcecast>::ensure(a);
  const Eigen::Index m = a.ndim() == 2 ? a.shape(0) : 0;
  Faces F(m, 3);
  const long long* p = d.data();
  for (Eigen::Index i = 0; i < m * 3; ++i) {
    if (p[i] < 0 || p[i] >= num_vertices)
      throw InvalidInput(name + ": face " + std::to_string(i / 3) + " references vertex " +
                         std::to_string(p[i]) + " but there are " + std::to_string(num_vertices) +
                         " vertices");
    F.data()[i] = static_cast<int>(p[i]);
  }
  return F;
}

Mesh mesh_from_python(const pyb::handle& obj, const std::string& name) {
  if (!(pyb::isinstance<pyb::tuple>(obj) || pyb::isinstance<pyb::list>(obj)) || pyb::len(obj) != 2)
    throw InvalidInput(name + ": expected a (V, F) pair of arrays or a file name");
  const pyb::sequence s = pyb::reinterpret_borrow<pyb::sequence>(obj);
  Mesh m;
  m.V = vertices_from_python(s[0], name + "[0] (V)");
  m.F = faces_from_python(s[1], m.V.rows(), name + "[1] (F)");
  return m;
}

pyb::tuple mesh_to_python(const Mesh& m) {
  return pyb::make_tuple(vertices_to_numpy(m.V), faces_to_numpy(m.F));
}

pyb::dict landmarks_to_python(const LandmarkPositions& p) {
  pyb::dict d;
  for (int k = 0; k < kNumLandmarks; ++k) {
    pyb::array_t<double> a(3);
    for (int c = 0; c < 3; ++c) a.mutable_at(c) = p(k, c);
    d[pyb::str(std::string(kLandmarkNames[size_t(k)]))] = a;
  }
  return d;
}

LandmarkPositions landmarks_from_python(const pyb::handle& obj, const std::string& name) {
  LandmarkPositions p;
  if (pyb::isinstance<pyb::dict>(obj)) {
    const pyb::dict d = pyb::reinterpret_borrow<pyb::dict>(obj);
    for (const auto& item : d) {
      const std::string key = pyb::str(item.first).cast<std::string>();
      if (landmark_index(key) < 0)
        throw InvalidInput(name + ": unknown landmark '" + key + "' (the 14 names are in " +
                           "bodyshape.LANDMARK_NAMES)");
    }
    for (int k = 0; k < kNumLandmarks; ++k) {
      const std::string key(kLandmarkNames[size_t(k)]);
      if (!d.contains(key)) throw InvalidInput(name + ": landmark '" + key + "' is missing");
      const pyb::array a = as_array(d[pyb::str(key)], name + "['" + key + "']");
      if (a.size() != 3 || a.ndim() != 1 || (dtype_kind(a) != 'f' && dtype_kind(a) != 'i'))
        throw InvalidInput(name + "['" + key + "']: expected 3 coordinates (metres), got shape " +
                           shape_text(a));
      const auto v = pyb::array_t<double, pyb::array::forcecast>::ensure(a);
      for (int c = 0; c < 3; ++c) p(k, c) = v.at(c);
    }
  } else {
    const pyb::array a = as_array(obj, name);
    if (a.ndim() != 2 || a.shape(0) != kNumLandmarks || a.shape(1) != 3 ||
        (dtype_kind(a) != 'f' && dtype_kind(a) != 'i'))
      throw InvalidInput(name + ": expected a dict name -> (3,) or a (14, 3) array of " +
                         "positions (metres), got shape " + shape_text(a));
    const auto v = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(a);
    std::memcpy(p.data(), v.data(), sizeof(double) * kNumLandmarks * 3);
  }
  for (int k = 0; k < kNumLandmarks; ++k)
    if (!p.row(k).allFinite())
      throw InvalidInput(name + ": landmark '" + std::string(kLandmarkNames[size_t(k)]) +
                         "' is not finite");
  return p;
}

std::vector<LandmarkPositions> landmark_sets_from_python(const pyb::handle& obj,
                                                         const std::string& name,
                                                         std::string* file) {
  if (is_path_like(obj)) {
    const std::string path = path_string(obj);
    if (file) *file = path;
    return read_landmarks(path);
  }
  if (pyb::isinstance<pyb::dict>(obj)) return {landmarks_from_python(obj, name)};
  if (pyb::isinstance<pyb::list>(obj) || pyb::isinstance<pyb::tuple>(obj)) {
    const pyb::sequence s = pyb::reinterpret_borrow<pyb::sequence>(obj);
    // A (14, 3) nested list is one set; a list of dicts or arrays is one set per scan.
    if (pyb::len(s) == kNumLandmarks && !pyb::isinstance<pyb::dict>(s[0]) &&
        as_array(s[0], name).ndim() == 1)
      return {landmarks_from_python(obj, name)};
    std::vector<LandmarkPositions> sets;
    for (size_t i = 0; i < pyb::len(s); ++i)
      sets.push_back(landmarks_from_python(s[i], name + "[" + std::to_string(i) + "]"));
    if (sets.empty()) throw InvalidInput(name + ": no landmark sets");
    return sets;
  }
  const pyb::array a = as_array(obj, name);
  if (a.ndim() == 3 && a.shape(1) == kNumLandmarks && a.shape(2) == 3) {
    std::vector<LandmarkPositions> sets;
    for (pyb::ssize_t i = 0; i < a.shape(0); ++i)
      sets.push_back(landmarks_from_python(a[pyb::int_(i)], name + "[" + std::to_string(i) + "]"));
    return sets;
  }
  return {landmarks_from_python(a, name)};
}

pyb::dict measurements_to_python(const Measurements& m) {
  pyb::dict d;
  d["height"] = m.height;
  d["chest"] = m.chest;
  d["waist"] = m.waist;
  d["hip"] = m.hip;
  return d;
}

pyb::dict posture_to_python(const Posture& p) {
  pyb::dict d;
  d["root_rotation"] = vector_to_numpy(p.root_rotation);
  d["scale"] = p.scale;
  d["translation"] = vector_to_numpy(p.translation);
  Eigen::MatrixXd R(kNumBones, 3);
  for (int b = 0; b < kNumBones; ++b) R.row(b) = p.rotation[size_t(b)].transpose();
  d["rotations"] = matrix_to_numpy(R);
  d["vector"] = vector_to_numpy(to_vector(p));
  return d;
}

pyb::dict seconds_to_python(const StageSeconds& s) {
  pyb::dict d;
  d["landmarks"] = s.landmarks;
  d["posture"] = s.posture;
  d["shape"] = s.shape;
  d["restriction"] = s.restriction;
  d["total"] = s.total();
  return d;
}

pyb::object json_to_python(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return pyb::none();
    case nlohmann::json::value_t::boolean:
      return pyb::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return pyb::int_(j.get<long long>());
    case nlohmann::json::value_t::number_unsigned:
      return pyb::int_(j.get<unsigned long long>());
    case nlohmann::json::value_t::number_float:
      return pyb::float_(j.get<double>());
    case nlohmann::json::value_t::string:
      return pyb::str(j.get<std::string>());
    case nlohmann::json::value_t::array: {
      pyb::list l;
      for (const auto& v : j) l.append(json_to_python(v));
      return l;
    }
    case nlohmann::json::value_t::object: {
      pyb::dict d;
      for (const auto& [k, v] : j.items()) d[pyb::str(k)] = json_to_python(v);
      return d;
    }
    default:
      return pyb::none();
  }
}

bool is_path_like(const pyb::handle& obj) {
  return pyb::isinstance<pyb::str>(obj) ||
         pyb::isinstance(obj, pyb::module_::import("os").attr("PathLike"));
}

std::string path_string(const pyb::handle& obj) {
  return pyb::module_::import("os").attr("fspath")(obj).cast<std::string>();
}

}  // namespace bodyshape::py
