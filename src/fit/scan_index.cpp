#include "bodyshape/fit/scan_index.h"

#include <cmath>
#include <utility>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"
#include "fit/vertex_kdtree.h"

namespace bodyshape {

namespace {
using fit_detail::VerticesAdaptor;
using Tree = fit_detail::VertexTree;
}  // namespace

struct ScanIndex::Impl {
  Mesh mesh;
  VerticesAdaptor adaptor;
  std::unique_ptr<Tree> tree;
};

ScanIndex::ScanIndex(const Mesh& scan) : impl_(std::make_unique<Impl>()) {
  if (scan.V.rows() == 0) throw InvalidInput("scan has no vertices");
  if (!scan.V.allFinite()) throw InvalidInput("scan has non-finite vertex positions");
  impl_->mesh = scan;
  if (!scan.has_normals()) {
    if (scan.F.rows() == 0) {
      throw InvalidInput(
          "scan has neither faces nor vertex normals; normals are needed for fitting");
    }
    impl_->mesh.N = vertex_normals(scan.V, scan.F);
  }
  impl_->adaptor.V = &impl_->mesh.V;
  impl_->tree =
      std::make_unique<Tree>(3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  impl_->tree->buildIndex();
}

ScanIndex::~ScanIndex() = default;
ScanIndex::ScanIndex(ScanIndex&&) noexcept = default;
ScanIndex& ScanIndex::operator=(ScanIndex&&) noexcept = default;

int ScanIndex::nearest(const Eigen::Vector3d& p, double* squared_distance) const {
  int idx = -1;
  double d2 = 0;
  nanoflann::KNNResultSet<double, int> rs(1);
  rs.init(&idx, &d2);
  impl_->tree->findNeighbors(rs, p.data(), nanoflann::SearchParams());
  if (squared_distance) *squared_distance = d2;
  return idx;
}

void ScanIndex::nearest(const Vertices& points, std::vector<int>& index,
                        std::vector<double>& squared_distance) const {
  const Eigen::Index n = points.rows();
  index.resize(static_cast<size_t>(n));
  squared_distance.resize(static_cast<size_t>(n));
#pragma omp parallel for schedule(dynamic, 256) if (n > 512)
  for (Eigen::Index i = 0; i < n; ++i) {
    index[static_cast<size_t>(i)] =
        nearest(points.row(i).transpose(), &squared_distance[static_cast<size_t>(i)]);
  }
}

void ScanIndex::k_nearest(const Eigen::Vector3d& p, int k, std::vector<int>& indices,
                          std::vector<double>& squared_distances) const {
  const int kk = std::min<int>(k, static_cast<int>(impl_->mesh.V.rows()));
  indices.resize(static_cast<size_t>(kk));
  squared_distances.resize(static_cast<size_t>(kk));
  nanoflann::KNNResultSet<double, int> rs(static_cast<size_t>(kk));
  rs.init(indices.data(), squared_distances.data());
  impl_->tree->findNeighbors(rs, p.data(), nanoflann::SearchParams());
}

const Vertices& ScanIndex::V() const {
  return impl_->mesh.V;
}
const Normals& ScanIndex::N() const {
  return impl_->mesh.N;
}
const Mesh& ScanIndex::mesh() const {
  return impl_->mesh;
}

}  // namespace bodyshape
