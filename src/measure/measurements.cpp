#include "bodyshape/measure/measurements.h"

#include <algorithm>

#include "bodyshape/core/error.h"
#include "bodyshape/skeleton/skeleton.h"

namespace bodyshape {

namespace {
// The trunk a tape measure goes round: the spine's bones, and at the hip level the pelvis and
// the tops of the thighs (the widest level of the buttocks lies where the skinning gives the
// vertices to the thighs: a section of the spine's faces alone ends there, and its hull changed
// by 4 mm of girth per mm of height).
bool trunk_bone(int b) {
  return b == bone::kLowerBack || b == bone::kUpperBack || b == bone::kHipL || b == bone::kHipR ||
         b == bone::kThighL || b == bone::kThighR;
}
}  // namespace

MeasurementLevel vertex_level(int v) {
  return MeasurementLevel{v, v, 0.0};
}

MeasurementTemplate make_measurement_template(const Faces& faces, const SkinWeights& weights,
                                              const MeasurementLevel& chest,
                                              const MeasurementLevel& waist,
                                              const MeasurementLevel& hip) {
  if (weights.cols() != 17) {
    throw InvalidInput("measurement template: weights must have 17 columns (the 17 bones), not " +
                       std::to_string(weights.cols()));
  }
  for (const MeasurementLevel* l : {&chest, &waist, &hip}) {
    if (!l->valid(weights.rows())) {
      throw InvalidInput("measurement template: a level's vertices are outside the " +
                         std::to_string(weights.rows()) + " vertices or its t outside [0, 1]");
    }
  }
  const std::vector<int> dominant = dominant_bones(weights);
  std::vector<char> trunk(static_cast<size_t>(weights.rows()), 0);
  for (size_t v = 0; v < dominant.size(); ++v) trunk[v] = trunk_bone(dominant[v]);
  MeasurementTemplate t;
  t.faces = faces;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    if (faces.row(f).maxCoeff() >= weights.rows() || faces.row(f).minCoeff() < 0) {
      throw InvalidInput("measurement template: face " + std::to_string(f) + " out of range");
    }
    if (trunk[size_t(faces(f, 0))] && trunk[size_t(faces(f, 1))] && trunk[size_t(faces(f, 2))]) {
      t.torso_faces.push_back(static_cast<int>(f));
    }
  }
  t.chest = chest;
  t.waist = waist;
  t.hip = hip;
  return t;
}

MeasurementTemplate make_measurement_template(const Faces& faces, const SkinWeights& weights,
                                              const TemplateLandmarks& landmarks) {
  if (landmarks.num_vertices != weights.rows()) {
    throw InvalidInput("measurement template: landmarks are for " +
                       std::to_string(landmarks.num_vertices) + " vertices, weights for " +
                       std::to_string(weights.rows()));
  }
  return make_measurement_template(faces, weights, vertex_level(landmarks.chest_level),
                                   vertex_level(landmarks.waist_level),
                                   vertex_level(landmarks.hip_level));
}

std::vector<Eigen::Vector2d> horizontal_section(const Vertices& V, const Faces& F,
                                                const std::vector<int>& faces, double y) {
  std::vector<Eigen::Vector2d> pts;
  auto visit = [&](Eigen::Index f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      const double ya = V(a, 1) - y, yb = V(b, 1) - y;
      if ((ya < 0) != (yb < 0)) {
        const double t = ya / (ya - yb);
        pts.emplace_back(V(a, 0) + t * (V(b, 0) - V(a, 0)), V(a, 2) + t * (V(b, 2) - V(a, 2)));
      }
    }
  };
  if (faces.empty()) {
    for (Eigen::Index f = 0; f < F.rows(); ++f) visit(f);
  } else {
    for (int f : faces) visit(f);
  }
  return pts;
}

double convex_hull_perimeter(std::vector<Eigen::Vector2d> p) {
  if (p.size() < 2) return 0.0;
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {  // lower hull
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {  // upper hull
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  double per = 0;
  for (size_t i = 0; i < h.size(); ++i) per += (h[(i + 1) % h.size()] - h[i]).norm();
  return per;
}

Measurements measure_standard_posture(const Vertices& V, const MeasurementTemplate& t) {
  if (V.rows() == 0 || t.faces.rows() == 0) throw InvalidInput("measure: empty mesh or template");
  if (t.faces.maxCoeff() >= V.rows()) {
    throw InvalidInput("measure: the mesh has " + std::to_string(V.rows()) +
                       " vertices, fewer than the template topology needs");
  }
  for (const MeasurementLevel* l : {&t.chest, &t.waist, &t.hip}) {
    if (!l->valid(V.rows())) throw InvalidInput("measure: a measurement level is out of range");
  }
  if (!V.allFinite()) throw InvalidInput("measure: non-finite vertex positions");
  Measurements m;
  // Height over the template's vertices only (the faces' vertices), not stray extra vertices.
  double lo = V(t.faces(0, 0), 1), hi = lo;
  for (Eigen::Index f = 0; f < t.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      lo = std::min(lo, V(t.faces(f, k), 1));
      hi = std::max(hi, V(t.faces(f, k), 1));
    }
  }
  m.height = hi - lo;
  auto girth = [&](const MeasurementLevel& level, const char* name) {
    const auto pts = horizontal_section(V, t.faces, t.torso_faces, level.height(V));
    if (pts.size() < 3)
      throw InvalidInput(std::string("measure: the ") + name + " plane misses the torso");
    return convex_hull_perimeter(pts);
  };
  m.chest = girth(t.chest, "chest");
  m.waist = girth(t.waist, "waist");
  m.hip = girth(t.hip, "hip");
  return m;
}

}  // namespace bodyshape
