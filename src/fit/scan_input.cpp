#include "bodyshape/fit/scan_input.h"

#include <cmath>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

double detect_unit_factor(double height, const ScanInputOptions& o) {
  for (const double f : {1.0, 0.01, 0.001}) {
    const double h = height * f;
    if (h >= o.min_height && h <= o.max_height) return f;
  }
  return 0;
}

PreparedScan prepare_scan(Mesh mesh, const std::string& source, const ScanInputOptions& o) {
  const auto fail = [&](const std::string& problem) {
    throw InvalidInput("scan " + source + ": " + problem);
  };
  if (mesh.num_vertices() == 0) fail("no vertices");
  if (mesh.num_faces() == 0)
    fail("no triangles (a point cloud has no surface normals, which the fit needs)");
  if (!mesh.V.allFinite()) fail("non-finite vertex coordinates");
  if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.num_vertices())
    fail("a face index is out of range");

  PreparedScan out;
  const BoundingBox box = bounding_box(mesh.V);
  const double height = box.max.y() - box.min.y();
  out.unit_factor = detect_unit_factor(height, o);
  if (out.unit_factor == 0) {
    std::ostringstream s;
    s << "vertical extent " << height << " (file units) is no person's height in m, cm or mm ("
      << o.min_height << "–" << o.max_height << " m expected, Y up)";
    fail(s.str());
  }
  if (out.unit_factor != 1) {
    mesh.V *= out.unit_factor;
    std::ostringstream s;
    s << "scan " << source << ": height " << height << " looks like "
      << (out.unit_factor == 0.01 ? "centimetres" : "millimetres") << "; converted to metres ("
      << height * out.unit_factor << " m)";
    out.messages.push_back(s.str());
  }

  // Debris: small components far from the body would otherwise attract nearest neighbours.
  int count = 0;
  const Eigen::VectorXi comp = connected_components(mesh.F, mesh.num_vertices(), &count);
  std::vector<int> size(static_cast<size_t>(count), 0);
  for (Eigen::Index i = 0; i < comp.size(); ++i) ++size[static_cast<size_t>(comp[i])];
  const double min_size = o.min_component_fraction * static_cast<double>(mesh.num_vertices());
  std::vector<int> keep_faces;
  keep_faces.reserve(static_cast<size_t>(mesh.num_faces()));
  for (Eigen::Index f = 0; f < mesh.num_faces(); ++f) {
    if (size[static_cast<size_t>(comp[mesh.F(f, 0)])] >= min_size)
      keep_faces.push_back(static_cast<int>(f));
  }
  for (int c = 0; c < count; ++c) {
    if (size[static_cast<size_t>(c)] >= min_size)
      ++out.components;
    else
      out.dropped_vertices += size[static_cast<size_t>(c)];
  }
  if (keep_faces.empty()) fail("every connected component is tiny (debris only)");
  if (out.dropped_vertices > 0) {
    out.mesh = submesh(mesh, keep_faces);
    out.messages.push_back("scan " + source + ": dropped " + std::to_string(out.dropped_vertices) +
                           " vertices of small debris components; kept " +
                           std::to_string(out.components) + " component(s)");
  } else {
    out.mesh = std::move(mesh);
  }
  return out;
}

LandmarkPositions snap_landmarks(const LandmarkPositions& given, const ScanIndex& scan,
                                 const std::string& source, const LandmarkSnapOptions& o,
                                 double* max_snap) {
  LandmarkPositions out;
  double worst = 0;
  for (int k = 0; k < kNumLandmarks; ++k) {
    const Eigen::Vector3d p = given.row(k).transpose();
    if (!p.allFinite())
      throw InvalidInput(source + ": landmark '" + std::string(kLandmarkNames[size_t(k)]) +
                         "' is not finite");
    double d2 = 0;
    const int v = scan.nearest(p, &d2);
    const double d = std::sqrt(d2);
    if (d > o.max_distance) {
      std::ostringstream s;
      s << source << ": landmark '" << kLandmarkNames[size_t(k)] << "' is " << d * 100
        << " cm from the scan (more than " << o.max_distance * 100
        << " cm): wrong scan, wrong units or a typo?";
      throw InvalidInput(s.str());
    }
    worst = std::max(worst, d);
    out.row(k) = scan.V().row(v);
  }
  if (max_snap) *max_snap = worst;
  return out;
}

LandmarkPositions landmarks_on_scan(const Vertices& V, const std::array<int, kNumLandmarks>& vertex,
                                    const ScanIndex& scan) {
  LandmarkPositions out;
  for (int k = 0; k < kNumLandmarks; ++k)
    out.row(k) = scan.V().row(scan.nearest(V.row(vertex[size_t(k)]).transpose()));
  return out;
}

}  // namespace bodyshape
