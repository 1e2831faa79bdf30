// Synthetic corruptions of the paper's §6.3 (see noise.h).
#include "bodyshape/synth/noise.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <random>
#include <set>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// A full-string number parse (std::from_chars: locale-independent, no trailing garbage).
bool parse_double(const std::string& s, double& out) {
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

void check_options(const NoiseOptions& o) {
  auto bad = [](const std::string& m) { throw InvalidInput("NoiseOptions: " + m); };
  if (!(o.gaussian >= 0) || !std::isfinite(o.gaussian)) bad("gaussian must be >= 0");
  if (!(o.outliers >= 0 && o.outliers <= 1)) bad("outliers must be a probability in [0, 1]");
  if (!(o.outlier_magnitude >= 0) || !std::isfinite(o.outlier_magnitude))
    bad("outlier_magnitude must be >= 0");
  if (o.holes < 0) bad("holes must be >= 0");
  if (!(o.hole_radius > 0) || !std::isfinite(o.hole_radius)) bad("hole_radius must be > 0");
}

// Graph-geodesic (Dijkstra over edges) distances from `seed`, up to `limit`; vertices farther
// away keep +inf. Only vertices of live faces are reachable (`nbrs` is built from them).
std::vector<double> dijkstra(const Vertices& V, const std::vector<std::vector<int>>& nbrs, int seed,
                             double limit) {
  std::vector<double> dist(nbrs.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
  dist[static_cast<std::size_t>(seed)] = 0;
  pq.emplace(0.0, seed);
  while (!pq.empty()) {
    const auto [d, v] = pq.top();
    pq.pop();
    if (d > dist[static_cast<std::size_t>(v)]) continue;
    for (int w : nbrs[static_cast<std::size_t>(v)]) {
      const double nd = d + (V.row(v) - V.row(w)).norm();
      if (nd <= limit && nd < dist[static_cast<std::size_t>(w)]) {
        dist[static_cast<std::size_t>(w)] = nd;
        pq.emplace(nd, w);
      }
    }
  }
  return dist;
}

Faces live_faces(const Faces& F, const std::vector<char>& removed) {
  Faces out(static_cast<Eigen::Index>(std::count(removed.begin(), removed.end(), 0)), 3);
  Eigen::Index k = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (!removed[static_cast<std::size_t>(f)]) out.row(k++) = F.row(f);
  return out;
}

// Number of connected components among vertices that have faces.
int surface_components(const Faces& F, Eigen::Index nv) {
  const Eigen::VectorXi label = connected_components(F, nv);
  std::set<int> ids;
  for (Eigen::Index f = 0; f < F.rows(); ++f) ids.insert(label(F(f, 0)));
  return static_cast<int>(ids.size());
}

}  // namespace

NoiseOptions parse_noise_spec(const std::string& spec) {
  NoiseOptions o;
  const std::string s = trim(spec);
  if (s.empty() || s == "none") return o;
  auto fail = [&](const std::string& m) { throw InvalidInput("noise spec '" + spec + "': " + m); };
  std::set<std::string> seen;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item = trim(item);
    if (item.empty()) fail("empty entry (stray comma)");
    const auto eq = item.find('=');
    if (eq == std::string::npos) fail("entry '" + item + "' is not key=value");
    const std::string key = trim(item.substr(0, eq)), val = trim(item.substr(eq + 1));
    if (key != "gaussian" && key != "outliers" && key != "holes" && key != "hole_radius")
      fail("unknown key '" + key + "' (known: gaussian, outliers, holes, hole_radius)");
    if (!seen.insert(key).second) fail("key '" + key + "' given twice");
    double v = 0;
    if (!parse_double(val, v)) fail(key + "='" + val + "' is not a finite number");
    if (v < 0) fail(key + " must not be negative (got " + val + ")");
    if (key == "gaussian") {
      o.gaussian = v;
    } else if (key == "outliers") {
      if (v > 1) fail("outliers is a probability per vertex, must be <= 1 (got " + val + ")");
      o.outliers = v;
    } else if (key == "holes") {
      if (v != std::floor(v) || v > 1e6) fail("holes must be a whole number (got " + val + ")");
      o.holes = static_cast<int>(v);
    } else {
      if (v == 0) fail("hole_radius must be > 0");
      o.hole_radius = v;
    }
  }
  if (s.back() == ',') fail("empty entry (stray comma)");
  return o;
}

std::string noise_spec(const NoiseOptions& o) {
  std::ostringstream s;
  s.precision(17);
  auto sep = [&] {
    if (s.tellp() > 0) s << ',';
  };
  if (o.gaussian > 0) sep(), s << "gaussian=" << o.gaussian;
  if (o.outliers > 0) sep(), s << "outliers=" << o.outliers;
  if (o.holes > 0) sep(), s << "holes=" << o.holes;
  if (o.hole_radius != NoiseOptions{}.hole_radius) sep(), s << "hole_radius=" << o.hole_radius;
  const std::string out = s.str();
  return out.empty() ? "none" : out;
}

std::string NoiseResult::summary() const {
  std::ostringstream s;
  s << "noise: sigma " << gaussian_sigma << " m (measured " << measured_sigma << " m), "
    << outlier_vertices.size() << " outliers (r = " << mean_edge_length << " m), " << holes_made
    << "/" << holes_requested << " holes (" << faces_removed << " faces removed)";
  if (!message.empty()) s << "; " << message;
  return s.str();
}

NoiseResult add_noise(const Mesh& mesh, const NoiseOptions& options) {
  check_options(options);
  if (mesh.F.rows() == 0) throw InvalidInput("add_noise: the mesh has no faces");
  if (!mesh.V.allFinite()) throw InvalidInput("add_noise: vertex coordinates are not finite");
  NoiseResult res;
  std::mt19937_64 rng(options.seed);

  const BoundingBox box = bounding_box(mesh.V);
  res.bounding_radius = (mesh.V.rowwise() - box.center().transpose()).rowwise().norm().maxCoeff();
  res.mean_edge_length = mean_edge_length(mesh.V, mesh.F);
  const Normals normals = mesh.has_normals() ? mesh.N : vertex_normals(mesh.V, mesh.F);

  // (1) Holes. A patch is accepted only if it is a clean disc: clear of every existing boundary
  //     (incl. earlier holes) by a margin, adding exactly one boundary loop and not splitting
  //     a component. So `holes_made` equals the change in the number of boundary loops.
  res.holes_requested = options.holes;
  std::vector<char> removed(static_cast<std::size_t>(mesh.F.rows()), 0);
  if (options.holes > 0) {
    const double radius = options.hole_radius * res.bounding_radius;
    const double margin = radius + 2.0 * res.mean_edge_length;
    const std::vector<std::vector<int>> vf = vertex_faces(mesh.F, mesh.V.rows());
    Faces cur = mesh.F;
    std::size_t loops = boundary_loops(cur).size();
    const int comps = surface_components(cur, mesh.V.rows());
    std::uniform_int_distribution<Eigen::Index> pick(0, mesh.V.rows() - 1);
    const int max_attempts = 10 * options.holes + 50;
    int attempts = 0;
    // Neighbours and boundary flags of the current surface, refreshed after each accepted hole.
    std::vector<std::vector<int>> nbrs_all = vertex_neighbors(cur, mesh.V.rows());
    std::vector<char> on_boundary(static_cast<std::size_t>(mesh.V.rows()), 0);
    for (const auto& loop : boundary_loops(cur))
      for (int v : loop) on_boundary[static_cast<std::size_t>(v)] = 1;
    while (res.holes_made < options.holes && attempts < max_attempts) {
      ++attempts;
      const int seed = static_cast<int>(pick(rng));
      if (nbrs_all[static_cast<std::size_t>(seed)].empty()) continue;  // removed or isolated
      const std::vector<double> dist = dijkstra(mesh.V, nbrs_all, seed, margin);
      bool clear = true;
      for (std::size_t v = 0; v < dist.size() && clear; ++v)
        if (std::isfinite(dist[v]) && on_boundary[v]) clear = false;
      if (!clear) continue;
      std::vector<char> trial = removed;
      int nrem = 0;
      for (std::size_t v = 0; v < dist.size(); ++v) {
        if (!(dist[v] <= radius)) continue;
        for (int f : vf[v])
          if (!trial[static_cast<std::size_t>(f)]) trial[static_cast<std::size_t>(f)] = 1, ++nrem;
      }
      const Faces next = live_faces(mesh.F, trial);
      if (next.rows() == 0) continue;
      const std::size_t next_loops = boundary_loops(next).size();
      if (next_loops != loops + 1 || surface_components(next, mesh.V.rows()) != comps) continue;
      removed = std::move(trial);
      cur = next;
      loops = next_loops;
      nbrs_all = vertex_neighbors(cur, mesh.V.rows());
      std::fill(on_boundary.begin(), on_boundary.end(), 0);
      for (const auto& loop : boundary_loops(cur))
        for (int v : loop) on_boundary[static_cast<std::size_t>(v)] = 1;
      res.faces_removed += nrem;
      ++res.holes_made;
    }
    if (res.holes_made < options.holes)
      res.message = "made " + std::to_string(res.holes_made) + " of " +
                    std::to_string(options.holes) + " holes in " + std::to_string(attempts) +
                    " attempts (mesh too small or too many boundaries for the hole radius)";
  }
  std::vector<int> keep, old;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    if (!removed[static_cast<std::size_t>(f)]) keep.push_back(static_cast<int>(f));
  res.mesh = options.holes > 0 ? submesh(mesh, keep, &old) : mesh;
  if (options.holes == 0) {
    old.resize(static_cast<std::size_t>(mesh.V.rows()));
    for (std::size_t i = 0; i < old.size(); ++i) old[i] = static_cast<int>(i);
  }
  Vertices& V = res.mesh.V;

  // (2) Gaussian noise, isotropic: N(0, σ²) per coordinate.
  res.gaussian_sigma = options.gaussian * res.bounding_radius;
  if (res.gaussian_sigma > 0) {
    std::normal_distribution<double> gauss(0.0, res.gaussian_sigma);
    double sq = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      for (int k = 0; k < 3; ++k) {
        const double e = gauss(rng);
        V(i, k) += e;
        sq += e * e;
      }
    res.measured_sigma = std::sqrt(sq / (3.0 * static_cast<double>(V.rows())));
  }

  // (3) Outliers: Bernoulli(p) per vertex, moved along the input normal by U[0, 4r].
  if (options.outliers > 0) {
    std::bernoulli_distribution coin(options.outliers);
    std::uniform_real_distribution<double> mag(0.0,
                                               options.outlier_magnitude * res.mean_edge_length);
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      if (!coin(rng)) continue;
      const double m = mag(rng);
      V.row(i) += m * normals.row(old[static_cast<std::size_t>(i)]);
      res.outlier_vertices.push_back(static_cast<int>(i));
      res.outlier_offsets.push_back(m);
    }
  }
  if (mesh.has_normals()) res.mesh.N = vertex_normals(res.mesh.V, res.mesh.F);
  return res;
}

}  // namespace bodyshape
