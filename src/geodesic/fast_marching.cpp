// Fast marching on triangle meshes (Kimmel & Sethian 1998); see the header for the method.
#include "bodyshape/geodesic/fast_marching.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "bodyshape/core/error.h"

namespace bodyshape {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint8_t kFar = 0, kTrial = 1, kAlive = 2, kBaseMask = 3, kRequired = 4;

// A face counts as degenerate when its area is below this fraction of its longest edge squared;
// its corners then get edge (Dijkstra) updates only, since the planar update is ill-posed.
constexpr double kDegenerateRatio = 1e-10;
// An unfolded vertex must lie this far (radians) inside the section of the obtuse corner, so
// both virtual corners are strictly acute.
constexpr double kSectionMargin = 1e-6;

using Vec2 = Eigen::Vector2d;

double cross2(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// The face other than f that contains both u and w (-1 on the boundary). Non-manifold edges
// take the first such face in index order.
int face_across(const std::vector<std::array<int, 3>>& faces, const std::vector<int>& vf_offset,
                const std::vector<int>& vf, int f, int u, int w) {
  for (int k = vf_offset[static_cast<size_t>(u)]; k < vf_offset[static_cast<size_t>(u) + 1]; ++k) {
    const int g = vf[static_cast<size_t>(k)];
    if (g == f) continue;
    const auto& t = faces[static_cast<size_t>(g)];
    if (t[0] == w || t[1] == w || t[2] == w) return g;
  }
  return -1;
}

}  // namespace

FastMarching::FastMarching(const Vertices& V, const Faces& F) {
  if (V.rows() > std::numeric_limits<int>::max() / 2) {
    throw InvalidInput("FastMarching: too many vertices (" + std::to_string(V.rows()) + ")");
  }
  const int nv = static_cast<int>(V.rows());
  for (int i = 0; i < nv; ++i) {
    if (!V.row(i).allFinite()) {
      throw InvalidInput("FastMarching: vertex " + std::to_string(i) +
                         " has a non-finite coordinate");
    }
  }
  auto geo = std::make_shared<Geometry>();
  Geometry& g = *geo;
  g.num_vertices = nv;
  g.faces.resize(static_cast<size_t>(F.rows()));
  g.face_area.resize(static_cast<size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      if (v < 0 || v >= nv) {
        throw InvalidInput("FastMarching: face " + std::to_string(f) + " has vertex index " +
                           std::to_string(v) + " outside 0.." + std::to_string(nv - 1));
      }
      g.faces[static_cast<size_t>(f)][static_cast<size_t>(k)] = v;
    }
    const auto& t = g.faces[static_cast<size_t>(f)];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      throw InvalidInput("FastMarching: face " + std::to_string(f) + " repeats a vertex");
    }
    const Eigen::Vector3d e1 = V.row(t[1]) - V.row(t[0]), e2 = V.row(t[2]) - V.row(t[0]);
    g.face_area[static_cast<size_t>(f)] = 0.5 * e1.cross(e2).norm();
  }

  // Vertex -> faces and vertex -> one-ring, as CSR arrays (counting sort keeps them ascending).
  const size_t nf = g.faces.size();
  g.vf_offset.assign(static_cast<size_t>(nv) + 1, 0);
  for (const auto& t : g.faces)
    for (int v : t) ++g.vf_offset[static_cast<size_t>(v) + 1];
  for (int v = 0; v < nv; ++v) g.vf_offset[v + 1] += g.vf_offset[v];
  g.vf.resize(3 * nf);
  {
    std::vector<int> fill(g.vf_offset.begin(), g.vf_offset.end() - 1);
    for (size_t f = 0; f < nf; ++f)
      for (int v : g.faces[f])
        g.vf[static_cast<size_t>(fill[static_cast<size_t>(v)]++)] = static_cast<int>(f);
  }
  g.nbr_offset.assign(static_cast<size_t>(nv) + 1, 0);
  {
    std::vector<int> ring;
    std::vector<std::vector<int>> rings(static_cast<size_t>(nv));
    for (int v = 0; v < nv; ++v) {
      ring.clear();
      for (int k = g.vf_offset[v]; k < g.vf_offset[v + 1]; ++k)
        for (int u : g.faces[static_cast<size_t>(g.vf[static_cast<size_t>(k)])])
          if (u != v) ring.push_back(u);
      std::sort(ring.begin(), ring.end());
      ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
      g.nbr_offset[v + 1] = g.nbr_offset[v] + static_cast<int>(ring.size());
      rings[static_cast<size_t>(v)] = ring;
    }
    g.nbr.reserve(static_cast<size_t>(g.nbr_offset[nv]));
    for (const auto& r : rings) g.nbr.insert(g.nbr.end(), r.begin(), r.end());
  }

  // Update stencils. Each corner (C; A, B) yields one stencil fired by A and one fired by B.
  struct Pending {
    int x;
    Stencil s;
  };
  std::vector<Pending> pending;
  pending.reserve(6 * nf + 16);
  auto add_corner = [&](int c, int a, int b, const Vec2& pa, const Vec2& pb) {
    // Inverse Gram matrix of (pa, pb), the corner's edge vectors in its (possibly unfolded) plane.
    const double aa = pa.squaredNorm(), ab = pa.dot(pb), bb = pb.squaredNorm();
    const double det = aa * bb - ab * ab;
    const bool ok = det > kDegenerateRatio * aa * bb;
    const double qaa = ok ? bb / det : 0, qab = ok ? -ab / det : 0, qbb = ok ? aa / det : 0;
    const double la = std::sqrt(aa), lb = std::sqrt(bb), h = std::abs(cross2(pa, pb));
    // Each stencil in the frame of its firing vertex: X on the x axis, Y above.
    pending.push_back({a, {c, ok ? b : -1, qaa, qab, qbb, la, ab / la, h / la}});
    pending.push_back({b, {c, ok ? a : -1, qbb, qab, qaa, lb, ab / lb, h / lb}});
  };
  auto pos3 = [&](int v) -> Eigen::Vector3d { return V.row(v).transpose(); };

  FastMarchingStats& st = g.stats;
  st.corners = static_cast<std::int64_t>(3 * nf);
  for (size_t f = 0; f < nf; ++f) {
    const auto& t = g.faces[f];
    double max_edge2 = 0;
    for (int k = 0; k < 3; ++k)
      max_edge2 = std::max(max_edge2, (pos3(t[k]) - pos3(t[(k + 1) % 3])).squaredNorm());
    const bool degenerate = g.face_area[f] <= kDegenerateRatio * max_edge2;
    if (degenerate) ++st.degenerate_faces;
    for (int k = 0; k < 3; ++k) {
      const int c = t[k], a = t[(k + 1) % 3], b = t[(k + 2) % 3];
      const Eigen::Vector3d ea = pos3(a) - pos3(c), eb = pos3(b) - pos3(c);
      const double la = ea.norm(), lb = eb.norm();
      if (degenerate || la == 0 || lb == 0) {
        // Edge updates only.
        pending.push_back({a, {c, -1, 0, 0, 0, la, 0, 0}});
        pending.push_back({b, {c, -1, 0, 0, 0, lb, 0, 0}});
        continue;
      }
      // The corner in its own plane: C at the origin, A on the x axis, B above it.
      const double cos_t = std::clamp(ea.dot(eb) / (la * lb), -1.0, 1.0);
      const double theta = std::acos(cos_t);
      const Vec2 pa(la, 0), pb(lb * cos_t, lb * std::sin(theta));
      if (cos_t >= 0) {
        add_corner(c, a, b, pa, pb);
        continue;
      }
      ++st.obtuse_corners;
      // Kimmel–Sethian unfolding: walk across the edge opposite C, unfolding each triangle into
      // the plane, until a vertex falls in the section lo < phi < hi (angles from CA), where
      // both virtual corners (C; A, D) and (C; D, B) are acute. Invariant: the current edge
      // (u, w) has u below the section and w above it, so the section crosses the strip.
      const double lo = theta - 0.5 * std::numbers::pi + kSectionMargin;
      const double hi = 0.5 * std::numbers::pi - kSectionMargin;
      int u = a, w = b, cur = static_cast<int>(f);
      Vec2 pu = pa, pw = pb, popp(0, 0);
      int found = -1;
      Vec2 pd;
      for (int step = 1; step <= kMaxUnfoldSteps; ++step) {
        const int gf = face_across(g.faces, g.vf_offset, g.vf, cur, u, w);
        if (gf < 0) break;
        const auto& tg = g.faces[static_cast<size_t>(gf)];
        const int x = tg[0] != u && tg[0] != w ? tg[0] : (tg[1] != u && tg[1] != w ? tg[1] : tg[2]);
        if (x == c) break;
        // Place x with its true distances to u and w, on the far side of (u, w) from popp.
        const double r1 = (pos3(x) - pos3(u)).norm(), r2 = (pos3(x) - pos3(w)).norm();
        const Vec2 e = pw - pu;
        const double len = e.norm();
        if (len == 0) break;
        const Vec2 ex = e / len, ey(-ex.y(), ex.x());
        const double along = (r1 * r1 - r2 * r2 + len * len) / (2 * len);
        const double h = std::sqrt(std::max(0.0, r1 * r1 - along * along));
        const double side = cross2(e, popp - pu) > 0 ? -1.0 : 1.0;
        const Vec2 px = pu + along * ex + side * h * ey;
        const double phi = std::atan2(px.y(), px.x());
        st.max_unfold_steps = std::max(st.max_unfold_steps, step);
        if (phi > lo && phi < hi) {
          found = x;
          pd = px;
          break;
        }
        cur = gf;
        if (phi <= lo) {  // x is on A's side of the section: continue across (x, w)
          popp = pu;
          u = x;
          pu = px;
        } else {  // on B's side: continue across (u, x)
          popp = pw;
          w = x;
          pw = px;
        }
      }
      if (found >= 0) {
        ++st.unfolded_corners;
        add_corner(c, a, found, pa, pd);
        add_corner(c, found, b, pd, pb);
      } else {
        // Boundary (or a very long strip): keep the obtuse corner; its upwind check rejects
        // fronts from outside the triangle, which then fall back to the edge updates.
        add_corner(c, a, b, pa, pb);
      }
    }
  }
  g.st_offset.assign(static_cast<size_t>(nv) + 1, 0);
  for (const auto& p : pending) ++g.st_offset[static_cast<size_t>(p.x) + 1];
  for (int v = 0; v < nv; ++v) g.st_offset[v + 1] += g.st_offset[v];
  g.st.resize(pending.size());
  {
    std::vector<int> fill(g.st_offset.begin(), g.st_offset.end() - 1);
    for (const auto& p : pending) g.st[static_cast<size_t>(fill[static_cast<size_t>(p.x)]++)] = p.s;
  }
  geo_ = std::move(geo);

  dist_.assign(static_cast<size_t>(nv), kInf);
  state_.assign(static_cast<size_t>(nv), kFar);
  heap_pos_.assign(static_cast<size_t>(nv), -1);
  origin_.assign(static_cast<size_t>(nv), -1);
}

double FastMarching::planar_update(const Stencil& s, double dx, double dy) {
  // Planar front through (X, dx) and (Y, dy) with unit speed (KS98 §3): find d_C such that the
  // linear interpolant has |grad d| = 1, i.e. u = (dx, dy) - d_C (1, 1) satisfies u^T Q u = 1,
  // Q the inverse Gram matrix of (X - C, Y - C).
  const double qx = s.qxx * dx + s.qxy * dy, qy = s.qxy * dx + s.qyy * dy;
  const double ssum = s.qxx + 2 * s.qxy + s.qyy;
  const double b = qx + qy;
  const double disc = b * b - ssum * (dx * qx + dy * qy - 1);
  if (disc < 0) return kInf;
  const double t = (b + std::sqrt(disc)) / ssum;
  // Causality (t >= both values) and upwind: the characteristic reaching C comes from inside
  // the corner, i.e. Q (d - t 1) <= 0 componentwise.
  if (t >= std::max(dx, dy) && qx - t * (s.qxx + s.qxy) <= 0 && qy - t * (s.qxy + s.qyy) <= 0) {
    return t;
  }
  return kInf;
}

bool FastMarching::point_source_update(const Stencil& s, double dx_total, double dy_total,
                                       double offset, double& t) {
  // Frame: C = 0, X = (len, 0), Y = (yx, yy). The virtual source S lies on the far side of XY
  // from C with |S - X| = dx, |S - Y| = dy, the distances without the source's initial value.
  const double dx = dx_total - offset, dy = dy_total - offset;
  const double ex0 = s.yx - s.len, ey0 = s.yy;
  const double l = std::sqrt(ex0 * ex0 + ey0 * ey0);
  const double ex = ex0 / l, ey = ey0 / l;
  const double along = (dx * dx - dy * dy + l * l) / (2 * l);
  const double h2 = dx * dx - along * along;
  if (h2 < 0) return false;  // |dx - dy| > |XY|: no such point, not a point-source front
  // Normal of XY pointing away from C (n . X > 0).
  double nx = -ey, ny = ex;
  if (nx * s.len < 0) {
    nx = -nx;
    ny = -ny;
  }
  const double h = std::sqrt(h2);
  const double sx = s.len + along * ex + h * nx, sy = along * ey + h * ny;
  // Upwind: S = alpha X + beta Y with alpha, beta >= 0, so the ray S -> C enters through XY.
  const double beta = sy / s.yy, alpha = (sx - beta * s.yx) / s.len;
  if (alpha < 0 || beta < 0) return false;
  const double tc = std::sqrt(sx * sx + sy * sy);
  if (tc < std::max(dx, dy)) return false;  // causality
  t = tc + offset;
  return true;
}

void FastMarching::reset() {
  for (int v : touched_) {
    dist_[static_cast<size_t>(v)] = kInf;
    state_[static_cast<size_t>(v)] = kFar;
    heap_pos_[static_cast<size_t>(v)] = -1;
  }
  touched_.clear();
  accepted_.clear();
  heap_.clear();
}

void FastMarching::sift_up(size_t i) {
  const int v = heap_[i];
  while (i > 0) {
    const size_t parent = (i - 1) / 2;
    if (!less(v, heap_[parent])) break;
    heap_[i] = heap_[parent];
    heap_pos_[static_cast<size_t>(heap_[i])] = static_cast<int>(i);
    i = parent;
  }
  heap_[i] = v;
  heap_pos_[static_cast<size_t>(v)] = static_cast<int>(i);
}

void FastMarching::sift_down(size_t i) {
  const size_t n = heap_.size();
  const int v = heap_[i];
  for (;;) {
    size_t child = 2 * i + 1;
    if (child >= n) break;
    if (child + 1 < n && less(heap_[child + 1], heap_[child])) ++child;
    if (!less(heap_[child], v)) break;
    heap_[i] = heap_[child];
    heap_pos_[static_cast<size_t>(heap_[i])] = static_cast<int>(i);
    i = child;
  }
  heap_[i] = v;
  heap_pos_[static_cast<size_t>(v)] = static_cast<int>(i);
}

void FastMarching::heap_push_or_decrease(int v) {
  int pos = heap_pos_[static_cast<size_t>(v)];
  if (pos < 0) {
    heap_.push_back(v);
    pos = static_cast<int>(heap_.size()) - 1;
  }
  sift_up(static_cast<size_t>(pos));
}

int FastMarching::heap_pop() {
  const int top = heap_.front();
  heap_pos_[static_cast<size_t>(top)] = -1;
  const int last = heap_.back();
  heap_.pop_back();
  if (!heap_.empty()) {
    heap_[0] = last;
    sift_down(0);
  }
  return top;
}

void FastMarching::march(int source, double max_distance) {
  FastMarchingOptions opt;
  opt.max_distance = max_distance;
  march(std::span<const int>(&source, 1), {}, opt);
}

void FastMarching::march(std::span<const int> sources, std::span<const double> initial,
                         const FastMarchingOptions& options) {
  const Geometry& g = *geo_;
  const int nv = g.num_vertices;
  if (!initial.empty() && initial.size() != sources.size()) {
    throw InvalidInput("FastMarching::march: " + std::to_string(initial.size()) +
                       " initial distances for " + std::to_string(sources.size()) + " sources");
  }
  if (!options.prune_at.empty() && options.prune_at.size() != static_cast<size_t>(nv)) {
    throw InvalidInput("FastMarching::march: prune_at has " +
                       std::to_string(options.prune_at.size()) + " values for " +
                       std::to_string(nv) + " vertices");
  }
  if (!(options.max_distance >= 0)) {
    throw InvalidInput("FastMarching::march: max_distance must be >= 0 (got " +
                       std::to_string(options.max_distance) + ")");
  }
  for (size_t i = 0; i < sources.size(); ++i) {
    if (sources[i] < 0 || sources[i] >= nv) {
      throw InvalidInput("FastMarching::march: source " + std::to_string(sources[i]) +
                         " outside 0.." + std::to_string(nv - 1));
    }
    if (!initial.empty() && !std::isfinite(initial[i])) {
      throw InvalidInput("FastMarching::march: initial distance of source " +
                         std::to_string(sources[i]) + " is not finite");
    }
  }
  reset();
  source_offset_.assign(initial.begin(), initial.end());
  if (initial.empty()) source_offset_.assign(sources.size(), 0.0);
  last_max_distance_ = options.max_distance;
  const double max_d = options.max_distance;
  const bool prune = !options.prune_at.empty();
  const bool point_source = options.front == FrontModel::kPointSource;

  for (size_t i = 0; i < sources.size(); ++i) {
    const int v = sources[i];
    const double d0 = initial.empty() ? 0.0 : initial[i];
    if (d0 < dist_[static_cast<size_t>(v)]) {
      if (state_[static_cast<size_t>(v)] == kFar) touched_.push_back(v);
      state_[static_cast<size_t>(v)] = kTrial;
      dist_[static_cast<size_t>(v)] = d0;
      origin_[static_cast<size_t>(v)] = static_cast<int>(i);
      heap_push_or_decrease(v);
    }
  }

  // Number of vertices in the heap that must still be accepted: the one-rings of accepted
  // vertices within max_distance (so every face touching the disk gets final values).
  std::int64_t required = 0;
  while (!heap_.empty()) {
    const double d_top = dist_[static_cast<size_t>(heap_.front())];
    if (d_top > max_d && required == 0) break;
    const int x = heap_pop();
    const size_t xs = static_cast<size_t>(x);
    if (state_[xs] & kRequired) --required;
    state_[xs] = kAlive;
    accepted_.push_back(x);
    const double dx = d_top;
    if (prune && !(dx < options.prune_at[xs])) continue;

    for (int k = g.st_offset[xs]; k < g.st_offset[xs + 1]; ++k) {
      const Stencil& s = g.st[static_cast<size_t>(k)];
      const size_t cs = static_cast<size_t>(s.c);
      if ((state_[cs] & kBaseMask) == kAlive) continue;
      double cand = dx + s.len;  // edge update (exact along the edge)
      if (s.y >= 0 && (state_[static_cast<size_t>(s.y)] & kBaseMask) == kAlive) {
        const double dy = dist_[static_cast<size_t>(s.y)];
        double t = kInf;
        // The point-source front needs X and Y reached from the same source (source tracking);
        // where the fronts of two sources meet, the planar front is the better model.
        const int ox = origin_[xs];
        if (!point_source || origin_[static_cast<size_t>(s.y)] != ox ||
            !point_source_update(s, dx, dy, source_offset_[static_cast<size_t>(ox)], t)) {
          t = planar_update(s, dx, dy);
        }
        cand = std::min(cand, t);
      }
      if (cand < dist_[cs]) {
        if (state_[cs] == kFar) {
          touched_.push_back(s.c);
          state_[cs] = kTrial;
        }
        dist_[cs] = cand;
        origin_[cs] = origin_[xs];
        heap_push_or_decrease(s.c);
      }
    }
    if (dx <= max_d && max_d < kInf) {
      for (int k = g.nbr_offset[xs]; k < g.nbr_offset[xs + 1]; ++k) {
        const size_t u = static_cast<size_t>(g.nbr[static_cast<size_t>(k)]);
        if (state_[u] == kTrial) {  // trial and not yet required
          state_[u] |= kRequired;
          ++required;
        }
      }
    }
  }
  // Vertices left in the heap have tentative values only: report them as not reached.
  for (int v : touched_)
    if ((state_[static_cast<size_t>(v)] & kBaseMask) != kAlive)
      dist_[static_cast<size_t>(v)] = kInf;
}

Eigen::VectorXd FastMarching::distance_vector() const {
  return Eigen::Map<const Eigen::VectorXd>(dist_.data(), static_cast<Eigen::Index>(dist_.size()));
}

Eigen::VectorXd geodesic_distances(const Mesh& mesh, std::span<const int> sources,
                                   const FastMarchingOptions& options) {
  FastMarching fm(mesh);
  fm.march(sources, {}, options);
  return fm.distance_vector();
}

Eigen::VectorXd geodesic_distances(const Mesh& mesh, int source, double max_distance) {
  FastMarching fm(mesh);
  fm.march(source, max_distance);
  return fm.distance_vector();
}

}  // namespace bodyshape
