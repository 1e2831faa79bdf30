// Geodesic distances on triangle meshes by fast marching (Kimmel & Sethian 1998, "Computing
// geodesic paths on manifolds", PNAS 95), the distance the paper uses everywhere: the geodesic
// disks of the landmark node potential (paper §4.1, DESIGN §4), the scale s of the shape space
// (paper §4.2, DESIGN §5) and the canonical forms of the edge potential (paper §4.1).
//
// Written by hand: no Debian package computes fast marching on triangle meshes (libigl, PMP,
// geometry-central and gptoolbox are not packaged; scikit-fmm and the ITK/VTK filters march on
// regular grids only), and the landmark step needs a marcher tuned for many small truncated
// runs on one mesh (DESIGN §4: 200 candidates x 14 landmarks per frame, disks of 20 cm).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// The wave front assumed inside one triangle by the local update.
enum class FrontModel {
  /// Kimmel & Sethian 1998: a planar front through the two known vertices. First order: near a
  /// point source the front's curvature makes it overestimate by ~h log(r/h), a few percent
  /// relative error (docs/RESULTS.md, "Accuracy of the pieces").
  kPlanar,
  /// A circular front: the point S with |S - X| = d_X, |S - Y| = d_Y is taken as the (unfolded)
  /// source and d_C = |S - C| (Novotni & Klein 2002, "Computing geodesic distances on triangular
  /// meshes"). Each vertex remembers which source's front reached it; the update is used only
  /// when X and Y share it (and subtracts that source's initial distance). Exact on a plane for
  /// a point source (any triangulation), and far more accurate near sources on curved meshes,
  /// where the 1-2 cm disk descriptors live (below 1 % relative error). Where S does not exist
  /// or lies outside the corner it falls back to the planar update, then to the edge updates;
  /// marching order, upwind and causality rules are those of kPlanar.
  kPointSource,
};

/// Options of one fast-marching run.
struct FastMarchingOptions {
  /// Local update (default: the point-source front; kPlanar is plain Kimmel–Sethian).
  FrontModel front = FrontModel::kPointSource;
  /// Truncation radius in metres: the march stops once the front has passed it. Every vertex
  /// at distance <= max_distance gets exactly the value a full march gives it, and so does
  /// every vertex sharing a face with one of them (so each face touching the disk is complete,
  /// as the disk area with partial triangles needs). +inf marches the whole component.
  double max_distance = std::numeric_limits<double>::infinity();
  /// Optional per-vertex bound (#V values in metres, or empty): a vertex whose distance is not
  /// below its bound is accepted but does not propagate, so the march stays inside the region
  /// where it improves on `prune_at`. Farthest-point sampling passes its current distance to the
  /// selected set, so each new source only marches its own Voronoi cell.
  std::span<const double> prune_at = {};
};

/// Statistics of the precomputation (how obtuse angles were handled).
struct FastMarchingStats {
  std::int64_t corners = 0;           ///< triangle corners (3 x #F)
  std::int64_t obtuse_corners = 0;    ///< corners with an angle > 90 degrees
  std::int64_t unfolded_corners = 0;  ///< obtuse corners split by unfolding (Kimmel–Sethian)
  std::int64_t degenerate_faces = 0;  ///< faces of (near) zero area: used for edge updates only
  int max_unfold_steps = 0;           ///< most triangles unfolded for one corner
};

/// Fast marching on one triangle mesh: the per-mesh precomputation (one-rings, vertex-face
/// incidence, per-corner update stencils with obtuse angles split) is done once in the
/// constructor; each march() reuses the buffers and touches only the vertices it reaches, so a
/// truncated march costs O(k log k) for k reached vertices, independent of the mesh size, and
/// allocates nothing once the buffers have grown.
///
/// Update rule (Kimmel & Sethian 1998, §3): vertices are accepted in increasing distance from a
/// binary heap; when X is accepted, every corner (C; X, Y) of a face at a vertex C not yet
/// accepted updates C by the edge d_X + |XC| (Dijkstra) and, if Y is accepted too, by the front
/// through (X, d_X) and (Y, d_Y) with unit speed (FrontModel), kept only when the front comes
/// from inside the corner (upwind condition) and d_C >= max(d_X, d_Y) (causality).
///
/// Obtuse triangles (choice: unfolding, KS98 §4): for a corner C with an angle > 90 degrees the
/// planar update is not monotone, so the corner is split at precomputation. The triangles across
/// the opposite edge are unfolded into the plane of (C, A, B) until an unfolded vertex D falls
/// in the section of C (the cone where both angles ACD and DCB are acute); the corner is then
/// replaced by the two acute virtual corners (C; A, D) and (C; D, B) with the unfolded lengths.
/// If no such D is found within `kMaxUnfoldSteps` triangles (boundary reached), the obtuse
/// corner is kept and its upwind check falls back to edge updates. Splitting the mesh instead
/// would change the vertex set, which registered meshes must keep.
///
/// Copying a FastMarching shares the (immutable) precomputation and gives the copy its own
/// buffers, so one copy per OpenMP thread is cheap.
class FastMarching {
 public:
  /// Most triangles unfolded to split one obtuse corner.
  static constexpr int kMaxUnfoldSteps = 12;

  /// Precomputes for the mesh (V: #V x 3 metres, F: #F x 3 vertex indices). Throws
  /// InvalidInput for out-of-range indices or non-finite coordinates.
  FastMarching(const Vertices& V, const Faces& F);
  explicit FastMarching(const Mesh& mesh) : FastMarching(mesh.V, mesh.F) {}

  /// Marches from `sources` (vertex indices), each starting at `initial[i]` metres (empty: all
  /// 0). The result is the distance to the nearest source plus its initial value. Throws
  /// InvalidInput for an out-of-range source, mismatched sizes or a non-finite initial value.
  void march(std::span<const int> sources, std::span<const double> initial = {},
             const FastMarchingOptions& options = {});
  /// Single source, optionally truncated at `max_distance` metres.
  void march(int source, double max_distance = std::numeric_limits<double>::infinity());

  /// Distance of vertex v from the last march in metres (+inf where it was not reached).
  double distance(int v) const { return dist_[static_cast<size_t>(v)]; }
  /// All #V distances of the last march (+inf where not reached).
  std::span<const double> distances() const { return dist_; }
  /// The same as a fresh Eigen vector (copies #V values).
  Eigen::VectorXd distance_vector() const;
  /// Vertices reached by the last march, in the order they were accepted (non-decreasing
  /// distance). Only these have finite distances.
  std::span<const int> reached() const { return accepted_; }

  int num_vertices() const { return geo_->num_vertices; }
  int num_faces() const { return static_cast<int>(geo_->faces.size()); }
  /// Vertex indices of face f.
  const std::array<int, 3>& face(int f) const { return geo_->faces[static_cast<size_t>(f)]; }
  /// Area of face f in m².
  double face_area(int f) const { return geo_->face_area[static_cast<size_t>(f)]; }
  /// Faces incident to vertex v.
  std::span<const int> vertex_faces(int v) const {
    const auto& g = *geo_;
    return {g.vf.data() + g.vf_offset[static_cast<size_t>(v)],
            g.vf.data() + g.vf_offset[static_cast<size_t>(v) + 1]};
  }
  /// One-ring neighbours of vertex v (vertices sharing a face with it).
  std::span<const int> neighbors(int v) const {
    const auto& g = *geo_;
    return {g.nbr.data() + g.nbr_offset[static_cast<size_t>(v)],
            g.nbr.data() + g.nbr_offset[static_cast<size_t>(v) + 1]};
  }
  const FastMarchingStats& stats() const { return geo_->stats; }
  /// Truncation radius of the last march (metres; +inf for a full march).
  double last_max_distance() const { return last_max_distance_; }

 private:
  /// One way a vertex C is updated when vertex X is accepted: by the edge (d_X + len) and, if
  /// the other corner vertex Y (-1 for a degenerate corner) is accepted too, by the front
  /// through X and Y. The corner is stored in X's frame: C at the origin, X at (len, 0), Y at
  /// (yx, yy) with yy > 0, and l = |XY|. Single precision (lengths relative to the corner, so
  /// ~1e-7 of an edge) keeps a stencil at 24 bytes: marching is bound by memory traffic.
  struct Stencil {
    int c;
    int y;
    float len, yx, yy, l;
  };
  struct Geometry {
    int num_vertices = 0;
    std::vector<std::array<int, 3>> faces;
    std::vector<double> face_area;
    std::vector<int> vf_offset, vf;    // vertex -> incident faces (CSR)
    std::vector<int> nbr_offset, nbr;  // vertex -> one-ring (CSR)
    std::vector<int> st_offset;        // vertex X -> stencils fired when X is accepted
    std::vector<Stencil> st;
    FastMarchingStats stats;
  };

  static double planar_update(const Stencil& s, double dx, double dy);
  static bool point_source_update(const Stencil& s, double dx, double dy, double offset, double& t);
  void reset();
  void heap_push_or_decrease(int v);
  int heap_pop();
  void sift_up(size_t i);
  void sift_down(size_t i);
  bool less(int a, int b) const {
    const double da = dist_[static_cast<size_t>(a)], db = dist_[static_cast<size_t>(b)];
    return da < db || (da == db && a < b);
  }

  std::shared_ptr<const Geometry> geo_;
  // Per-march buffers (#V each), reset only where touched.
  std::vector<double> dist_;
  std::vector<std::uint8_t> state_;    // kFar / kTrial / kAlive, | kRequired
  std::vector<int> heap_pos_;          // position in heap_, -1 if not in it
  std::vector<int> origin_;            // index of the source whose front set the value
  std::vector<double> source_offset_;  // initial value per source of the current march
  std::vector<int> heap_;
  std::vector<int> touched_;  // every vertex given a finite tentative value
  std::vector<int> accepted_;
  double last_max_distance_ = std::numeric_limits<double>::infinity();
};

/// Convenience: geodesic distances (#V, metres, +inf where not reached) from `sources` by one
/// fast march. For repeated queries on one mesh construct a FastMarching once instead.
Eigen::VectorXd geodesic_distances(const Mesh& mesh, std::span<const int> sources,
                                   const FastMarchingOptions& options = {});
/// Single-source convenience wrapper.
Eigen::VectorXd geodesic_distances(const Mesh& mesh, int source,
                                   double max_distance = std::numeric_limits<double>::infinity());

}  // namespace bodyshape
