// Helpers of the mesh I/O tests: random meshes with a fixed seed, exact mesh comparison and
// the check that an error is an IOError naming the file and the problem.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/mesh.h"

namespace bodyshape::testing {

/// A random mesh (not a manifold: random triangles over random vertices) whose coordinates
/// span many magnitudes, signs, -0.0, subnormals and the extremes of double, so a round trip
/// that loses a bit anywhere shows.
inline Mesh random_mesh(std::uint64_t seed, int num_vertices, int num_faces, bool normals,
                        bool colors) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-30, 30);
  std::uniform_int_distribution<int> vertex(0, num_vertices - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  const double specials[] = {0.0,
                             -0.0,
                             1.0,
                             0.1,
                             std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::lowest(),
                             std::numeric_limits<double>::min(),
                             std::numeric_limits<double>::denorm_min(),
                             -std::numeric_limits<double>::denorm_min(),
                             1e-310,
                             123456789.123456789};
  Mesh m;
  m.V.resize(num_vertices, 3);
  for (int v = 0; v < num_vertices; ++v) {
    for (int k = 0; k < 3; ++k) {
      const int i = 3 * v + k;
      m.V(v, k) = i < static_cast<int>(std::size(specials)) ? specials[i]
                                                            : std::ldexp(unit(rng), exponent(rng));
    }
  }
  m.F.resize(num_faces, 3);
  for (int f = 0; f < num_faces; ++f) {
    for (int k = 0; k < 3; ++k) m.F(f, k) = vertex(rng);
  }
  if (normals) {
    m.N.resize(num_vertices, 3);
    for (int v = 0; v < num_vertices; ++v) {
      Eigen::RowVector3d n(unit(rng), unit(rng), unit(rng));
      m.N.row(v) = n / std::max(n.norm(), 1e-12);
    }
  }
  if (colors) {
    m.C.resize(num_vertices, 3);
    for (int v = 0; v < num_vertices; ++v) {
      for (int k = 0; k < 3; ++k) m.C(v, k) = static_cast<std::uint8_t>(byte(rng));
    }
  }
  return m;
}

/// Bit-exact equality of positions (and normals, colours), faces and vertex order. Doubles
/// are compared with == and by sign, so -0.0 must come back as -0.0.
inline void expect_same_mesh(const Mesh& a, const Mesh& b, bool check_colors = true) {
  ASSERT_EQ(a.V.rows(), b.V.rows());
  ASSERT_EQ(a.F.rows(), b.F.rows());
  int mismatches = 0;
  for (Eigen::Index v = 0; v < a.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (!(a.V(v, k) == b.V(v, k)) || std::signbit(a.V(v, k)) != std::signbit(b.V(v, k))) {
        if (++mismatches < 5)
          ADD_FAILURE() << "vertex " << v << "." << k << ": " << a.V(v, k) << " became "
                        << b.V(v, k);
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(a.F, b.F);
  ASSERT_EQ(a.N.rows(), b.N.rows());
  EXPECT_TRUE(a.N == b.N);
  if (check_colors) {
    ASSERT_EQ(a.C.rows(), b.C.rows());
    EXPECT_TRUE(a.C == b.C);
  }
}

/// Expects `fn` to throw an IOError whose message contains `path` and `phrase`.
inline void expect_io_error(const std::function<void()>& fn, const std::string& path,
                            const std::string& phrase) {
  try {
    fn();
    ADD_FAILURE() << "no error; expected one containing \"" << phrase << "\"";
  } catch (const IOError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(phrase), std::string::npos) << "expected \"" << phrase << "\" in: " << what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an IOError: " << e.what();
  }
}

}  // namespace bodyshape::testing
