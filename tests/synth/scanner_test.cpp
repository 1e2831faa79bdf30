#include "bodyshape/synth/scanner.h"

#include <gtest/gtest.h>

#include <iostream>

#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {
namespace {

TEST(Scanner, SphereProbe) {
  Mesh s = icosphere(0.3, 5);
  s.V.rowwise() += Eigen::RowVector3d(0, 1, 0);
  ScanResult r = scan({s});
  std::cout << r.summary() << "\n";
  Eigen::VectorXd d =
      ((r.scan.V.rowwise() - Eigen::RowVector3d(0, 1, 0)).rowwise().norm().array() - 0.3).matrix();
  std::cout << "max " << d.cwiseAbs().maxCoeff() << " mean " << d.cwiseAbs().mean()
            << " signed mean " << d.mean() << "\n";
  Normals fn = face_normals(r.scan.V, r.scan.F);
  int agree = 0;
  for (int f = 0; f < r.scan.F.rows(); ++f) {
    Eigen::RowVector3d c = (r.scan.V.row(r.scan.F(f, 0)) + r.scan.V.row(r.scan.F(f, 1)) +
                            r.scan.V.row(r.scan.F(f, 2))) /
                               3 -
                           Eigen::RowVector3d(0, 1, 0);
    agree += fn.row(f).dot(c) > 0;
  }
  std::cout << "outward faces " << agree << "/" << r.scan.F.rows() << " loops "
            << boundary_loops(r.scan.F).size() << "\n";
}

}  // namespace
}  // namespace bodyshape
