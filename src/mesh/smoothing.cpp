#include "bodyshape/mesh/smoothing.h"

#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

Mesh taubin_smooth(const Mesh& mesh, const TaubinOptions& o) {
  if (o.iterations < 0) throw InvalidInput("Taubin smoothing: negative iteration count");
  if (!(o.lambda > 0 && o.lambda < 1) || !(o.mu < -o.lambda))
    throw InvalidInput("Taubin smoothing: need 0 < lambda < 1 and mu < -lambda");
  Mesh out = mesh;
  if (o.iterations == 0 || mesh.F.rows() == 0) return out;
  const std::vector<std::vector<int>> ring = vertex_neighbors(mesh.F, mesh.V.rows());
  Vertices next(out.V.rows(), 3);
  for (int step = 0; step < 2 * o.iterations; ++step) {
    const double f = step % 2 == 0 ? o.lambda : o.mu;
#pragma omp parallel for schedule(static)
    for (Eigen::Index i = 0; i < out.V.rows(); ++i) {
      const auto& r = ring[static_cast<size_t>(i)];
      if (r.empty()) {  // isolated vertex: kept
        next.row(i) = out.V.row(i);
        continue;
      }
      Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
      for (int j : r) c += out.V.row(j);
      c /= static_cast<double>(r.size());
      next.row(i) = out.V.row(i) + f * (c - out.V.row(i));
    }
    out.V.swap(next);
  }
  if (mesh.has_normals()) out.N = vertex_normals(out.V, out.F);
  return out;
}

}  // namespace bodyshape
