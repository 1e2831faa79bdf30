// Shared fixtures of the synth tests: one MakeHuman model per test binary (loading it parses
// ~6 million target lines), and a nearest-vertex signed distance to a body surface.
#pragma once

#include <nanoflann.hpp>
#include <string>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/makehuman.h"
#include "test_util.h"

namespace bodyshape::testing {

/// The model of makehuman_dir(), loaded on first use and shared by every synth test.
inline const MakeHumanModel& shared_makehuman_model() {
  static const MakeHumanModel model(makehuman_dir());
  return model;
}

/// Signed distance of query points to a body surface, estimated from the nearest body vertex
/// p (k-d tree, nanoflann) and its area-weighted normal n: signed = (x − p)·n (negative =
/// inside), unsigned = |x − p|. On the 13380-vertex body (edges ≈ 1 cm) the normal projection
/// is within a millimetre or two of the true surface distance near the surface.
class BodyDistance {
 public:
  explicit BodyDistance(const Mesh& body)
      : V_(body.V),
        N_(vertex_normals(body.V, body.F)),
        adaptor_{&V_},
        tree_(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    tree_.buildIndex();
  }
  /// Per query row: signed distance (m) and unsigned distance (m).
  void query(const Vertices& X, std::vector<double>* signed_d,
             std::vector<double>* unsigned_d) const {
    signed_d->resize(static_cast<size_t>(X.rows()));
    unsigned_d->resize(static_cast<size_t>(X.rows()));
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const double q[3] = {X(i, 0), X(i, 1), X(i, 2)};
      unsigned idx = 0;  // nanoflann 1.4 AccessorType (uint32)
      double d2 = 0;
      tree_.knnSearch(q, 1, &idx, &d2);
      const Eigen::RowVector3d diff = X.row(i) - V_.row(static_cast<Eigen::Index>(idx));
      (*signed_d)[static_cast<size_t>(i)] = diff.dot(N_.row(static_cast<Eigen::Index>(idx)));
      (*unsigned_d)[static_cast<size_t>(i)] = diff.norm();
    }
  }

 private:
  struct Adaptor {
    const Vertices* V;
    size_t kdtree_get_point_count() const { return static_cast<size_t>(V->rows()); }
    double kdtree_get_pt(size_t i, size_t d) const {
      return (*V)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
    }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>,
                                                   Adaptor, 3>;
  Vertices V_;
  Normals N_;
  Adaptor adaptor_;
  Tree tree_;
};

/// The q-quantile (0..1) of `v` (copy, nth_element).
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace bodyshape::testing
