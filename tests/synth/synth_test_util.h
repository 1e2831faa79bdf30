// Shared fixtures of the synth tests: one MakeHuman model per test binary (loading it parses
// ~6 million target lines), and a signed point-to-surface distance to a body.
#pragma once

#include <limits>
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

/// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection §5.1.5), with its
/// barycentric coordinates in `bary`.
inline Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                           const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                           Eigen::Vector3d* bary) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return *bary = {1, 0, 0}, a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return *bary = {0, 1, 0}, b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return *bary = {1 - v, v, 0}, a + v * ab;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return *bary = {0, 0, 1}, c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return *bary = {1 - w, 0, w}, a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return *bary = {0, 1 - w, w}, b + w * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  *bary = {1 - v - w, v, w};
  return a + ab * v + ac * w;
}

/// Signed distance of query points to a body surface: the exact closest point on the faces
/// around the k nearest body vertices (k-d tree, nanoflann), signed by the vertex normals
/// interpolated at that point (negative = inside). Brute force over all faces would give the
/// same closest point for points within a few cm of a body with ~1 cm edges.
class BodyDistance {
 public:
  explicit BodyDistance(const Mesh& body)
      : V_(body.V),
        F_(body.F),
        N_(vertex_normals(body.V, body.F)),
        VF_(vertex_faces(body.F, body.V.rows())),
        adaptor_{&V_},
        tree_(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    tree_.buildIndex();
  }
  /// Per query row: signed distance (m) and unsigned distance (m).
  void query(const Vertices& X, std::vector<double>* signed_d,
             std::vector<double>* unsigned_d) const {
    constexpr size_t k = 8;
    signed_d->resize(static_cast<size_t>(X.rows()));
    unsigned_d->resize(static_cast<size_t>(X.rows()));
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const Eigen::Vector3d x = X.row(i).transpose();
      const double q[3] = {x.x(), x.y(), x.z()};
      unsigned idx[k];  // nanoflann 1.4 AccessorType (uint32)
      double d2[k];
      const size_t found = tree_.knnSearch(q, k, idx, d2);
      double best = std::numeric_limits<double>::infinity();
      double best_signed = 0;
      for (size_t n = 0; n < found; ++n) {
        for (const int f : VF_[idx[n]]) {
          Eigen::Vector3d bary;
          const Eigen::Vector3d c =
              closest_on_triangle(x, V_.row(F_(f, 0)).transpose(), V_.row(F_(f, 1)).transpose(),
                                  V_.row(F_(f, 2)).transpose(), &bary);
          const double d = (x - c).norm();
          if (d < best) {
            best = d;
            const Eigen::Vector3d nrm = bary(0) * N_.row(F_(f, 0)).transpose() +
                                        bary(1) * N_.row(F_(f, 1)).transpose() +
                                        bary(2) * N_.row(F_(f, 2)).transpose();
            best_signed = (x - c).dot(nrm) < 0 ? -d : d;
          }
        }
      }
      (*signed_d)[static_cast<size_t>(i)] = best_signed;
      (*unsigned_d)[static_cast<size_t>(i)] = best;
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
  Faces F_;
  Normals N_;
  std::vector<std::vector<int>> VF_;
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
