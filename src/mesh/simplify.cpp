#include "bodyshape/mesh/simplify.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <string>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

namespace {

// The mesh made of the faces `indices` (a flat triangle list into mesh.V): its vertices in input
// order, attributes carried, normals re-estimated.
SimplifyResult compact(const Mesh& mesh, const std::vector<unsigned>& indices) {
  Mesh faces = mesh;
  faces.F.resize(static_cast<Eigen::Index>(indices.size() / 3), 3);
  for (size_t i = 0; i < indices.size(); ++i)
    faces.F(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = int(indices[i]);
  std::vector<int> all(static_cast<size_t>(faces.F.rows())), old_index;
  for (size_t f = 0; f < all.size(); ++f) all[f] = static_cast<int>(f);
  SimplifyResult r;
  r.mesh = submesh(faces, all, &old_index);
  r.source_vertex =
      Eigen::Map<const Eigen::VectorXi>(old_index.data(), Eigen::Index(old_index.size()));
  if (mesh.has_normals()) r.mesh.N = vertex_normals(r.mesh.V, r.mesh.F);
  return r;
}

Eigen::Index referenced(const std::vector<unsigned>& indices, size_t num_vertices) {
  std::vector<char> used(num_vertices, 0);
  for (unsigned i : indices) used[i] = 1;
  return std::count(used.begin(), used.end(), 1);
}

}  // namespace

SimplifyResult simplify(const Mesh& mesh, Eigen::Index target_vertices) {
  if (target_vertices < 4)
    throw InvalidInput("simplify: the target vertex count must be at least 4, not " +
                       std::to_string(target_vertices));
  if (!mesh.V.allFinite()) throw InvalidInput("simplify: the mesh has non-finite vertices");
  if (mesh.F.size() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows()))
    throw InvalidInput("simplify: a face indexes outside the mesh's vertices");
  std::vector<unsigned> indices(static_cast<size_t>(mesh.F.size()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) indices[static_cast<size_t>(3 * f + c)] = unsigned(mesh.F(f, c));
  const size_t nv = static_cast<size_t>(mesh.V.rows());
  const Eigen::Index have = referenced(indices, nv);
  if (have <= target_vertices) return compact(mesh, indices);

  // meshoptimizer works on floats, its error relative to the mesh's extent.
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> P = mesh.V.cast<float>();
  const float scale = meshopt_simplifyScale(P.data(), nv, 3 * sizeof(float));
  // The target is a face count: a surface of V vertices has about 2V faces. Aim by that ratio,
  // then correct it by what the collapses gave (a few rounds; the count is monotone in it).
  double faces_per_vertex = double(mesh.F.rows()) / double(have);
  std::vector<unsigned> out(indices.size());
  // Kept: the largest result within the target, else the smallest one.
  std::vector<unsigned> best;
  Eigen::Index best_count = 0;
  float error = 0;
  for (int round = 0; round < 6; ++round) {
    const size_t target_faces =
        std::max<size_t>(1, static_cast<size_t>(faces_per_vertex * double(target_vertices)));
    float e = 0;
    const size_t n = meshopt_simplify(out.data(), indices.data(), indices.size(), P.data(), nv,
                                      3 * sizeof(float), 3 * target_faces, 1.0f, 0, &e);
    const std::vector<unsigned> cur(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n));
    const Eigen::Index got = referenced(cur, nv);
    const bool fits = got <= target_vertices, best_fits = best_count <= target_vertices;
    if (best.empty() || (fits && (!best_fits || got > best_count)) ||
        (!fits && !best_fits && got < best_count)) {
      best = cur;
      best_count = got;
      error = e;
    }
    if ((fits && got >= target_vertices * 97 / 100) || got == 0) break;
    faces_per_vertex *= double(target_vertices) / double(got);
  }
  SimplifyResult r = compact(mesh, best);
  r.error = double(error) * double(scale);
  return r;
}

}  // namespace bodyshape
