// MakeHuman clothes (`.mhclo`) and proxy meshes (`.proxy`): meshes bound to the body by three
// reference vertices each, so they follow any shape of the base mesh (DESIGN §8).
//
// Vertex i of the garment/proxy = w1 p[a] + w2 p[b] + w3 p[c] + offset ⊙ s, where p are the
// shaped base vertices (all 19158: clothes often reference helper vertices such as the tights)
// and s is the per-axis scale |p[u].axis − p[v].axis| / den of the `x_scale/y_scale/z_scale u v
// den` lines. Units: MakeHuman stores offsets and den in decimetres; both are scaled by 0.1
// here, so s is unitless (≈ 1 on the base mesh) and the fit is in metres when p is. The fit is
// homogeneous of degree 1 in p (scaling the body scales the garment), which the tests check.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skinning.h"
#include "bodyshape/synth/makehuman.h"

namespace bodyshape {

/// A clothing item or proxy mesh with its binding to the base mesh.
struct ProxyFit {
  std::string name;              ///< the file's `name`
  std::filesystem::path source;  ///< the .mhclo / .proxy file it was read from
  /// The garment mesh of `obj_file` in its own coordinates (metres, triangulated); vertex i
  /// is bound by row i of ref/weight/offset.
  Mesh mesh;
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> ref;  ///< #G by 3 base vertex indices
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> weight;  ///< #G by 3 (any sign)
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> offset;  ///< #G by 3, metres
  /// Per axis (x, y, z) the base vertices u, v and den (metres) of the `*_scale` lines.
  /// has_scale false (no scale lines) means s = (1, 1, 1).
  bool has_scale = false;
  Eigen::Matrix<int, 3, 2, Eigen::RowMajor> scale_ref =
      Eigen::Matrix<int, 3, 2, Eigen::RowMajor>::Zero();
  Eigen::Vector3d scale_den = Eigen::Vector3d::Ones();
  /// Base vertices hidden under this garment (`delete_verts`), ascending.
  std::vector<int> delete_verts;
  int z_depth = 50;  ///< MakeHuman's layering order (higher = further out), 50 if absent
};

/// Reads a .mhclo or .proxy file and its `obj_file` (relative to the file's folder, ×0.1).
/// Lines: `key value…` headers (name, obj_file, x/y/z_scale u v den, z_depth, verts, delete_verts;
/// others such as uuid, tag, material, max_pole are ignored), then under `verts` one line per
/// garment vertex, either `a b c w1 w2 w3 dx dy dz` (offset optional) or a single index `a`
/// (copies that vertex), and under `delete_verts` indices and ranges `i - j`. Throws IOError
/// with path and line for a malformed line, an index outside [0, num_base_vertices), non-finite
/// values, a zero den, or a vertex count that differs from the OBJ's.
ProxyFit read_proxy(const std::filesystem::path& path,
                    int num_base_vertices = kMakeHumanVertexCount);

/// The per-axis scale s (unitless) of `fit` on the base vertices `p` (#V by 3).
Eigen::Vector3d proxy_scale(const ProxyFit& fit, const Vertices& p);

/// #G by 3 garment vertices fitted to the shaped base vertices `p` (all 19158 rows, or at
/// least every referenced row), in the units of p (DESIGN §8 formula above).
Vertices fit_proxy(const ProxyFit& fit, const Vertices& p);

/// The fitted garment as a mesh (fit_proxy vertices, the garment's faces).
Mesh fit_proxy_mesh(const ProxyFit& fit, const Vertices& p);

/// #G by #bones skinning weights of the garment, interpolated from its reference vertices
/// (DESIGN §8 "pose them with skinning weights interpolated from their three reference body
/// vertices"): row i = Σ_k w_ik · body_weights.row(ref_ik); blended entries ≤ 1e-4 (including
/// the negative ones that extrapolating barycentric weights produce) are dropped and the row is
/// renormalised to sum 1. (MakeHuman's proxy.getVertexWeights drops each product w·weight
/// ≤ 1e-4 before summing; summing first keeps small contributions that add up.) A row left empty
/// takes the row of the reference vertex with the largest weight. `body_weights` needs a row for
/// every referenced base vertex (pass weights of all 19158 vertices); InvalidInput otherwise.
SkinWeights interpolate_weights(const ProxyFit& fit, const SkinWeights& body_weights);

}  // namespace bodyshape
