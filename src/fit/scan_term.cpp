#include "bodyshape/fit/scan_term.h"

#include <Eigen/CholmodSupport>
#include <cmath>
#include <string>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

namespace {

// Signed distance of p outside the scan along the outer normal of scan vertex k.
double outside(const ScanIndex& scan, Eigen::Index k, const Eigen::RowVector3d& p) {
  return scan.N().row(k).dot(p - scan.V().row(k));
}

}  // namespace

double share_outside(const Vertices& V, const ScanIndex& scan, double distance,
                     double max_distance) {
  if (V.rows() == 0) return 0;
  std::vector<int> nn;
  std::vector<double> d2;
  scan.nearest(V, nn, d2);
  int count = 0;
  for (Eigen::Index j = 0; j < V.rows(); ++j)
    if (d2[static_cast<size_t>(j)] <= max_distance * max_distance &&
        outside(scan, nn[static_cast<size_t>(j)], V.row(j)) > distance)
      ++count;
  return static_cast<double>(count) / static_cast<double>(V.rows());
}

Vertices apply_scan_term(const Vertices& start, const LaplaceTopology& topo, const ScanIndex& scan,
                         const ScanTermOptions& o) {
  if (!(o.weight >= 0) || !std::isfinite(o.weight) || !(o.max_distance > 0) || o.rounds < 1)
    throw InvalidInput(
        "apply_scan_term: options out of range (weight >= 0, max_distance > 0, rounds >= 1)");
  const Eigen::Index n = start.rows();
  if (topo.num_vertices() != n)
    throw InvalidInput("apply_scan_term: " + std::to_string(n) + " vertices for a topology of " +
                       std::to_string(topo.num_vertices()));
  if (o.weight == 0) return start;
  // ‖L d‖² on each coordinate: the bi-Laplacian LᵀL; the hinge couples only a vertex's own
  // coordinates, so the normal equations are LᵀL per coordinate plus a 3×3 block per paired
  // vertex. Only the paired vertices' blocks enter the pattern: the coordinates of the others stay
  // uncoupled, which keeps the factor's fill (and the factorisation, the cost of this step) about
  // half of a pattern with every vertex's block, at the price of one symbolic analysis per round.
  // CHOLMOD's supernodal factorisation (SuiteSparse) takes 0.26–0.34 s per round on a 13 380-
  // vertex body where Eigen's simplicial LDLᵀ took 0.36–0.81 s.
  const Eigen::SparseMatrix<double> L = combinatorial_laplacian(topo);
  const Eigen::SparseMatrix<double> LtL = Eigen::SparseMatrix<double>(L.transpose()) * L;
  std::vector<Eigen::Triplet<double>> base;
  base.reserve(static_cast<size_t>(3 * LtL.nonZeros() + 3 * n));
  for (int k = 0; k < LtL.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(LtL, k); it; ++it)
      for (int c = 0; c < 3; ++c)
        base.emplace_back(3 * int(it.row()) + c, 3 * int(it.col()) + c, it.value());
  // A tiny multiple of the identity fixes the translation where no pair constrains it.
  for (int i = 0; i < 3 * int(n); ++i) base.emplace_back(i, i, 1e-9);
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>> solver;  // A is positive definite
  Vertices V = start;
  for (int round = 0; round < o.rounds; ++round) {
    std::vector<int> nn;
    std::vector<double> d2;
    scan.nearest(V, nn, d2);
    const Normals N = vertex_normals(V, topo.faces());
    std::vector<Eigen::Triplet<double>> t = base;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * n);
    int active = 0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const auto k = static_cast<Eigen::Index>(nn[static_cast<size_t>(j)]);
      if (d2[static_cast<size_t>(j)] > o.max_distance * o.max_distance) continue;
      if (N.row(j).dot(scan.N().row(k)) <= 0) continue;  // the vertex faces another surface
      const double s = outside(scan, k, V.row(j));
      if (s <= 0 && !o.two_sided) continue;  // inside: clothes may lie between body and scan
      // ω (nᵀd + s)²: block ω n nᵀ, right side −ω s n.
      const Eigen::Vector3d nrm = scan.N().row(k).transpose();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          t.emplace_back(3 * int(j) + r, 3 * int(j) + c, o.weight * nrm[r] * nrm[c]);
      rhs.segment<3>(3 * j) -= o.weight * s * nrm;
      ++active;
    }
    if (active == 0) break;
    Eigen::SparseMatrix<double> A(3 * n, 3 * n);
    A.setFromTriplets(t.begin(), t.end());
    solver.compute(A);
    if (solver.info() != Eigen::Success)
      throw InvalidInput("apply_scan_term: the normal equations could not be factorised");
    const Eigen::VectorXd d = solver.solve(rhs);
    for (Eigen::Index j = 0; j < n; ++j) V.row(j) += d.segment<3>(3 * j).transpose();
  }
  return V;
}

}  // namespace bodyshape
