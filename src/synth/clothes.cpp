#include "bodyshape/synth/clothes.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "io/parse_util.h"

namespace bodyshape {

namespace {

using io_detail::parse_number;

std::vector<std::string_view> tokens(std::string_view line) {
  return io_detail::split_tokens(line);
}

bool is_keyword(std::string_view tok) {
  return !tok.empty() && ((tok.front() >= 'a' && tok.front() <= 'z') ||
                          (tok.front() >= 'A' && tok.front() <= 'Z') || tok.front() == '_');
}

class LineParser {
 public:
  LineParser(const std::filesystem::path& path, long line, int num_base_vertices)
      : path_(path), line_(line), n_(num_base_vertices) {}

  [[noreturn]] void fail(const std::string& problem) const {
    throw IOError(path_.string(), line_, problem);
  }
  int vertex(std::string_view tok) const {
    long long v = 0;
    if (!parse_number(tok, v)) fail("bad vertex index '" + std::string(tok) + "'");
    if (v < 0 || v >= n_) {
      fail("vertex index " + std::to_string(v) + " outside [0, " + std::to_string(n_) + ")");
    }
    return static_cast<int>(v);
  }
  double real(std::string_view tok) const {
    double v = 0;
    if (!parse_number(tok, v)) fail("bad number '" + std::string(tok) + "'");
    if (!std::isfinite(v)) fail("non-finite number '" + std::string(tok) + "'");
    return v;
  }

 private:
  const std::filesystem::path& path_;
  long line_;
  int n_;
};

}  // namespace

ProxyFit read_proxy(const std::filesystem::path& path, int num_base_vertices) {
  const std::string text = read_text_file(path);
  ProxyFit fit;
  fit.source = path;
  std::string obj_file;
  std::array<bool, 3> have_scale = {false, false, false};
  enum class Section { kHeader, kVerts, kDelete };
  Section section = Section::kHeader;
  std::vector<std::array<int, 3>> refs;
  std::vector<std::array<double, 6>> wo;  // w1 w2 w3 dx dy dz (decimetres)
  std::vector<int> deleted;

  long line_no = 0;
  std::istringstream in(text);
  std::string raw;
  while (std::getline(in, raw)) {
    ++line_no;
    const auto tok = tokens(raw);
    if (tok.empty() || tok[0].front() == '#') continue;
    const LineParser p(path, line_no, num_base_vertices);
    if (is_keyword(tok[0])) {
      const std::string_view key = tok[0];
      if (key == "name") {
        if (tok.size() < 2) p.fail("'name' without a value");
        fit.name = std::string(tok[1]);
        for (size_t k = 2; k < tok.size(); ++k) {
          fit.name += ' ';
          fit.name += tok[k];
        }
      } else if (key == "obj_file") {
        if (tok.size() != 2) p.fail("'obj_file' needs one file name");
        obj_file = std::string(tok[1]);
      } else if (key == "x_scale" || key == "y_scale" || key == "z_scale") {
        if (tok.size() != 4) p.fail(std::string(key) + " needs 'u v den'");
        const int axis = key[0] - 'x';
        fit.scale_ref(axis, 0) = p.vertex(tok[1]);
        fit.scale_ref(axis, 1) = p.vertex(tok[2]);
        const double den = p.real(tok[3]);
        if (!(den > 0.0)) p.fail(std::string(key) + ": den must be positive");
        fit.scale_den(axis) = den * kMakeHumanScale;
        have_scale[static_cast<size_t>(axis)] = true;
      } else if (key == "z_depth") {
        if (tok.size() != 2 || !parse_number(tok[1], fit.z_depth)) {
          p.fail("'z_depth' needs one integer");
        }
      } else if (key == "verts") {
        section = Section::kVerts;
      } else if (key == "delete_verts") {
        section = Section::kDelete;
      } else if (key == "weights" || key.find("shear_") != std::string_view::npos) {
        // Per-bone weight lists and shear transforms: none of the CC0 assets uses them.
        p.fail("unsupported keyword '" + std::string(key) + "'");
      }
      // Other keys (uuid, basemesh, tag, description, material, max_pole,
      // vertexboneweights_file, ...) carry nothing the fit needs. As in MakeHuman's reader, a
      // keyword line does not end a section: shoes02.mhclo puts `material` between `verts`
      // and its reference lines.
      continue;
    }
    switch (section) {
      case Section::kVerts: {
        if (tok.size() == 1) {
          const int a = p.vertex(tok[0]);
          refs.push_back({a, a, a});
          wo.push_back({1.0, 0.0, 0.0, 0.0, 0.0, 0.0});
        } else if (tok.size() == 6 || tok.size() == 9) {
          std::array<int, 3> r{};
          std::array<double, 6> v{};
          for (int k = 0; k < 3; ++k)
            r[static_cast<size_t>(k)] = p.vertex(tok[static_cast<size_t>(k)]);
          for (size_t k = 3; k < tok.size(); ++k) v[k - 3] = p.real(tok[k]);
          refs.push_back(r);
          wo.push_back(v);
        } else {
          p.fail("expected 'a b c w1 w2 w3 [dx dy dz]' or one index, got " +
                 std::to_string(tok.size()) + " fields");
        }
        break;
      }
      case Section::kDelete: {
        for (size_t k = 0; k < tok.size(); ++k) {
          if (tok[k] == "-") {
            if (deleted.empty() || k + 1 >= tok.size()) p.fail("dangling range '-'");
            const int hi = p.vertex(tok[++k]);
            const int lo = deleted.back();
            if (hi < lo) p.fail("descending range");
            for (int v = lo + 1; v <= hi; ++v) deleted.push_back(v);
          } else {
            deleted.push_back(p.vertex(tok[k]));
          }
        }
        break;
      }
      case Section::kHeader:
        p.fail("numeric line outside a 'verts' or 'delete_verts' section");
    }
  }
  if (obj_file.empty()) throw IOError(path.string(), "no 'obj_file' line");
  if (refs.empty()) throw IOError(path.string(), "no reference vertices ('verts' section)");
  const int scale_lines = static_cast<int>(std::count(have_scale.begin(), have_scale.end(), true));
  if (scale_lines != 0 && scale_lines != 3) {
    throw IOError(path.string(), "needs all three of x_scale, y_scale, z_scale or none");
  }
  fit.has_scale = scale_lines == 3;

  MeshReadOptions ro;
  ro.scale = kMakeHumanScale;
  const auto obj_path = path.parent_path() / obj_file;
  fit.mesh = read_obj(obj_path, ro).mesh;
  if (fit.mesh.num_vertices() != static_cast<Eigen::Index>(refs.size())) {
    throw IOError(path.string(), std::to_string(refs.size()) + " reference lines but " +
                                     obj_path.filename().string() + " has " +
                                     std::to_string(fit.mesh.num_vertices()) + " vertices");
  }
  const auto n = static_cast<Eigen::Index>(refs.size());
  fit.ref.resize(n, 3);
  fit.weight.resize(n, 3);
  fit.offset.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& r = refs[static_cast<size_t>(i)];
    const auto& v = wo[static_cast<size_t>(i)];
    for (int k = 0; k < 3; ++k) {
      fit.ref(i, k) = r[static_cast<size_t>(k)];
      fit.weight(i, k) = v[static_cast<size_t>(k)];
      fit.offset(i, k) = v[static_cast<size_t>(k + 3)] * kMakeHumanScale;  // dm -> m
    }
  }
  std::sort(deleted.begin(), deleted.end());
  deleted.erase(std::unique(deleted.begin(), deleted.end()), deleted.end());
  fit.delete_verts = std::move(deleted);
  return fit;
}

namespace {

Eigen::Index max_ref(const ProxyFit& fit) {
  Eigen::Index m = fit.ref.size() ? fit.ref.maxCoeff() : -1;
  if (fit.has_scale) m = std::max<Eigen::Index>(m, fit.scale_ref.maxCoeff());
  return m;
}

}  // namespace

Eigen::Vector3d proxy_scale(const ProxyFit& fit, const Vertices& p) {
  if (!fit.has_scale) return Eigen::Vector3d::Ones();
  if (fit.scale_ref.maxCoeff() >= p.rows()) {
    throw InvalidInput("proxy_scale: '" + fit.name + "' references vertex " +
                       std::to_string(fit.scale_ref.maxCoeff()) + " of " +
                       std::to_string(p.rows()));
  }
  Eigen::Vector3d s;
  for (int axis = 0; axis < 3; ++axis) {
    // MakeHuman proxy.py TMatrix.getMatrix: |co1[axis] - co2[axis]| / den.
    s(axis) = std::abs(p(fit.scale_ref(axis, 0), axis) - p(fit.scale_ref(axis, 1), axis)) /
              fit.scale_den(axis);
  }
  return s;
}

Vertices fit_proxy(const ProxyFit& fit, const Vertices& p) {
  if (max_ref(fit) >= p.rows()) {
    throw InvalidInput("fit_proxy: '" + fit.name + "' references vertex " +
                       std::to_string(max_ref(fit)) + " but the body has " +
                       std::to_string(p.rows()) + " vertices (pass all 19158)");
  }
  const Eigen::Vector3d s = proxy_scale(fit, p);
  Vertices out(fit.ref.rows(), 3);
  for (Eigen::Index i = 0; i < fit.ref.rows(); ++i) {
    // DESIGN §8: v = w1 p[a] + w2 p[b] + w3 p[c] + offset ⊙ scale.
    out.row(i) = fit.weight(i, 0) * p.row(fit.ref(i, 0)) + fit.weight(i, 1) * p.row(fit.ref(i, 1)) +
                 fit.weight(i, 2) * p.row(fit.ref(i, 2)) +
                 fit.offset.row(i).cwiseProduct(s.transpose());
  }
  return out;
}

Mesh fit_proxy_mesh(const ProxyFit& fit, const Vertices& p) {
  Mesh m;
  m.V = fit_proxy(fit, p);
  m.F = fit.mesh.F;
  return m;
}

SkinWeights interpolate_weights(const ProxyFit& fit, const SkinWeights& body_weights) {
  if (fit.ref.size() && fit.ref.maxCoeff() >= body_weights.rows()) {
    throw InvalidInput("interpolate_weights: '" + fit.name + "' references vertex " +
                       std::to_string(fit.ref.maxCoeff()) + " but the weights have " +
                       std::to_string(body_weights.rows()) + " rows (pass all 19158)");
  }
  // Blended weights at or below this are dropped (MakeHuman's cut-off, proxy.getVertexWeights).
  constexpr double kDropBelow = 1e-4;
  const Eigen::Index bones = body_weights.cols();
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd row = Eigen::VectorXd::Zero(bones);
  std::vector<Eigen::Index> touched;
  for (Eigen::Index i = 0; i < fit.ref.rows(); ++i) {
    touched.clear();
    for (int k = 0; k < 3; ++k) {
      const double w = fit.weight(i, k);
      if (w == 0.0) continue;
      for (SkinWeights::InnerIterator it(body_weights, fit.ref(i, k)); it; ++it) {
        if (row(it.col()) == 0.0) touched.push_back(it.col());
        row(it.col()) += w * it.value();
      }
    }
    std::sort(touched.begin(), touched.end());
    touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
    double sum = 0.0;
    for (const Eigen::Index c : touched) {
      if (row(c) <= kDropBelow) row(c) = 0.0;
      sum += row(c);
    }
    if (sum <= 0.0) {
      // Every blend entry dropped (only possible with negative weights): copy the row of the
      // reference vertex with the largest barycentric weight.
      Eigen::Index k = 0;
      fit.weight.row(i).maxCoeff(&k);
      for (const Eigen::Index c : touched) row(c) = 0.0;
      touched.clear();
      sum = 0.0;
      for (SkinWeights::InnerIterator it(body_weights, fit.ref(i, k)); it; ++it) {
        touched.push_back(it.col());
        row(it.col()) = it.value();
        sum += it.value();
      }
    }
    for (const Eigen::Index c : touched) {
      if (row(c) > 0.0 && sum > 0.0) triplets.emplace_back(i, c, row(c) / sum);
      row(c) = 0.0;
    }
  }
  SkinWeights out(fit.ref.rows(), bones);
  out.setFromTriplets(triplets.begin(), triplets.end());
  return out;
}

}  // namespace bodyshape
