// A scan (frame F_i) prepared for fitting: vertices, outer normals and a k-d tree for the
// nearest-neighbour queries NN(v) of paper §5.2–5.3 (nanoflann, exact search, as the paper's ANN).
#pragma once

#include <memory>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

class ScanIndex {
 public:
  /// Builds the tree over `scan.V`. Normals: scan.N if present, else area-weighted vertex normals
  /// from the faces (a point cloud without normals or faces is rejected: the normal test of the
  /// paper needs them). InvalidInput for an empty or non-finite scan.
  explicit ScanIndex(const Mesh& scan);
  ~ScanIndex();
  ScanIndex(ScanIndex&&) noexcept;
  ScanIndex& operator=(ScanIndex&&) noexcept;

  /// Index of the scan vertex nearest to p, and its squared distance.
  int nearest(const Eigen::Vector3d& p, double* squared_distance = nullptr) const;
  /// Nearest scan vertex of every row of `points` (#P × 3) and its squared distance, queried in
  /// parallel (OpenMP); `index` and `squared_distance` are resized to #P.
  void nearest(const Vertices& points, std::vector<int>& index,
               std::vector<double>& squared_distance) const;
  /// The k nearest scan vertices (sorted by distance).
  void k_nearest(const Eigen::Vector3d& p, int k, std::vector<int>& indices,
                 std::vector<double>& squared_distances) const;

  const Vertices& V() const;
  const Normals& N() const;
  const Mesh& mesh() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bodyshape
