#include "bodyshape/measure/measurements.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"

namespace bodyshape {
namespace {

double ramanujan(double a, double b) {
  const double h = (a - b) * (a - b) / ((a + b) * (a + b));
  return std::numbers::pi * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));
}

TEST(Measure, ConvexHullPerimeterAnalytic) {
  // Unit square plus interior points: perimeter 4.
  std::vector<Eigen::Vector2d> p = {{0, 0},     {1, 0},     {1, 1},  {0, 1},
                                    {0.5, 0.5}, {0.2, 0.7}, {1, 0.5}};
  EXPECT_NEAR(convex_hull_perimeter(p), 4.0, 1e-12);
  EXPECT_EQ(convex_hull_perimeter({}), 0.0);
  EXPECT_NEAR(convex_hull_perimeter({{0, 0}, {3, 4}}), 10.0, 1e-12);  // degenerate: there and back
  // Random points inside a circle plus the circle's 1000-gon: the hull is the polygon.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.7, 0.7);
  std::vector<Eigen::Vector2d> q;
  for (int i = 0; i < 500; ++i) q.emplace_back(u(rng), u(rng));
  for (int i = 0; i < 1000; ++i) {
    const double t = 2 * std::numbers::pi * i / 1000;
    q.emplace_back(std::cos(t), std::sin(t));
  }
  EXPECT_NEAR(convex_hull_perimeter(q), 2000 * std::sin(std::numbers::pi / 1000), 1e-9);
}

TEST(Measure, EllipticCylinderSectionGivesRamanujansPerimeter) {
  const double a = 0.16, b = 0.11;  // a torso-like ellipse, metres
  const Mesh c = cylinder(a, b, 1.2, 256, 10);
  for (double y : {0.13, 0.5, 0.77, 1.05}) {
    const double per = convex_hull_perimeter(horizontal_section(c.V, c.F, {}, y));
    EXPECT_NEAR(per / ramanujan(a, b), 1.0, 0.01) << "y = " << y;
  }
}

TEST(Measure, StandardPostureMeasurementsOfASyntheticTorso) {
  // A cylinder as "body": all vertices weighted to lower_back so every face is torso.
  const double a = 0.15, b = 0.1, h = 1.7;
  const Mesh c = cylinder(a, b, h, 200, 17);
  SkinWeights W(c.V.rows(), 17);
  for (Eigen::Index v = 0; v < c.V.rows(); ++v) W.insert(v, v % 2 == 0 ? 0 : 1) = 1.0;
  W.makeCompressed();
  TemplateLandmarks lm;
  lm.num_vertices = static_cast<int>(c.V.rows());
  lm.chest_level = 200 * 13;  // ring 13 of 17
  lm.waist_level = 200 * 10;
  lm.hip_level = 200 * 8 + 7;
  const MeasurementTemplate t = make_measurement_template(c.F, W, lm);
  EXPECT_EQ(t.torso_faces.size(), size_t(c.F.rows()));
  // Planes exactly through vertex rings: nudge the levels off the ring so edges cross cleanly.
  Vertices V = c.V;
  V(lm.chest_level, 1) += 1e-4;
  V(lm.waist_level, 1) += 1e-4;
  V(lm.hip_level, 1) += 1e-4;
  const Measurements m = measure_standard_posture(V, t);
  EXPECT_NEAR(m.height, h, 1e-12);
  EXPECT_NEAR(m.chest / ramanujan(a, b), 1.0, 0.01);
  EXPECT_NEAR(m.waist / ramanujan(a, b), 1.0, 0.01);
  EXPECT_NEAR(m.hip / ramanujan(a, b), 1.0, 0.01);
  // Arms excluded: weight the upper half's vertices to a non-torso bone, the chest plane misses.
  SkinWeights W2(c.V.rows(), 17);
  for (Eigen::Index v = 0; v < c.V.rows(); ++v) W2.insert(v, c.V(v, 1) > 1.0 ? 5 : 0) = 1.0;
  const MeasurementTemplate t2 = make_measurement_template(c.F, W2, lm);
  EXPECT_LT(t2.torso_faces.size(), size_t(c.F.rows()));
  EXPECT_THROW(measure_standard_posture(V, t2), InvalidInput);
  EXPECT_THROW(measure_standard_posture(V.topRows(10), t), InvalidInput);
}

// The pelvis and thighs are trunk (the hip level lies where the skinning gives the vertices to
// the thighs), the arms are not; a plane between two vertices lies at (1 − t)·y(a) + t·y(b): a
// frustum whose girth grows with height measures the girth of that height.
TEST(Measure, PlanesBetweenVerticesAndTheThighsInTheTrunk) {
  const double a = 0.15, b = 0.1, h = 1.7;
  Mesh c = cylinder(a, b, h, 200, 17);
  const double y0 = c.V.col(1).minCoeff();
  for (Eigen::Index v = 0; v < c.V.rows(); ++v) {
    const double grow = 1 + 0.5 * (c.V(v, 1) - y0);
    c.V(v, 0) *= grow;
    c.V(v, 2) *= grow;
  }
  SkinWeights W(c.V.rows(), 17);  // the lower half to the left thigh, the rest to lower_back
  for (Eigen::Index v = 0; v < c.V.rows(); ++v) W.insert(v, c.V(v, 1) - y0 < 0.8 ? 10 : 0) = 1.0;
  W.makeCompressed();
  const int ring5 = 200 * 5, ring6 = 200 * 6, ring11 = 200 * 11;
  const MeasurementLevel hip{ring5, ring6, 0.25};
  const MeasurementTemplate t =
      make_measurement_template(c.F, W, vertex_level(ring11), vertex_level(ring11), hip);
  EXPECT_EQ(t.torso_faces.size(), size_t(c.F.rows()));
  const double y = 0.75 * c.V(ring5, 1) + 0.25 * c.V(ring6, 1);
  EXPECT_NEAR(hip.height(c.V), y, 1e-12);
  const double grow = 1 + 0.5 * (y - y0);
  EXPECT_NEAR(measure_standard_posture(c.V, t).hip / ramanujan(a * grow, b * grow), 1.0, 0.01);
  // The same lower half given to a forearm is left out: the hip plane finds no trunk.
  SkinWeights W2(c.V.rows(), 17);
  for (Eigen::Index v = 0; v < c.V.rows(); ++v) W2.insert(v, c.V(v, 1) - y0 < 0.8 ? 5 : 0) = 1.0;
  const MeasurementTemplate t2 =
      make_measurement_template(c.F, W2, vertex_level(ring11), vertex_level(ring11), hip);
  EXPECT_THROW(measure_standard_posture(c.V, t2), InvalidInput);
  // A level outside the vertices or with t outside [0, 1] is refused.
  EXPECT_THROW(make_measurement_template(c.F, W, vertex_level(ring11), vertex_level(ring11),
                                         MeasurementLevel{ring5, ring6, 1.5}),
               InvalidInput);
  EXPECT_THROW(make_measurement_template(c.F, W, vertex_level(-1), vertex_level(ring11), hip),
               InvalidInput);
}

}  // namespace
}  // namespace bodyshape
