#include "bodyshape/fit/scan_input.h"

#include <cmath>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/quality.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

double unit_factor_from_area(double area, const ScanInputOptions& o) {
  for (const double f : {1.0, 0.01, 0.001}) {
    const double a = area * f * f;
    if (a >= o.min_area && a <= o.max_area) return f;
  }
  return 0;
}

namespace {

// The length of the body along the landmark tree from the head to the ankles (head_top, sternum,
// navel, crotch, then knee and ankle, the mean of both sides; DESIGN §4): about 90 % of the
// height, in any posture and orientation.
double length_along_body(const LandmarkPositions& l) {
  const auto d = [&](int a, int b) { return (l.row(a) - l.row(b)).norm(); };
  const double trunk = d(0, 1) + d(1, 2) + d(2, 3);
  return trunk + 0.5 * (d(3, 10) + d(10, 12) + d(3, 11) + d(11, 13));
}

}  // namespace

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

  // Units (DESIGN §2): from the surface area, which neither the posture nor the orientation
  // changes (a crouching or lying person has no height to go by).
  PreparedScan out;
  const double area = face_areas(mesh.V, mesh.F).sum();
  out.unit_factor = unit_factor_from_area(area, o);
  if (out.unit_factor == 0) {
    std::ostringstream s;
    s << "surface area " << area << " (file units squared) is no person's in m², cm² or mm² ("
      << o.min_area << "–" << o.max_area << " m² expected)";
    fail(s.str());
  }
  if (out.unit_factor != 1) {
    mesh.V *= out.unit_factor;
    std::ostringstream s;
    s << "scan " << source << ": surface area " << area << " (file units squared) looks like "
      << (out.unit_factor == 0.01 ? "centimetres" : "millimetres") << "; converted to metres ("
      << area * out.unit_factor * out.unit_factor << " m²)";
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
        << " cm from the scan (more than the " << o.max_distance * 100
        << " cm of --max-landmark-distance): wrong scan, wrong units or a typo?";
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

std::vector<std::string> check_fit_landmarks(std::vector<LandmarkPositions>& given,
                                             const std::vector<Mesh>& scans,
                                             const std::vector<double>& unit_factors,
                                             const std::vector<std::string>& scan_names,
                                             bool per_scan, const std::string& source,
                                             bool source_is_file) {
  const auto fail = [&](const std::string& problem) {
    if (source_is_file) throw IOError(source, problem);
    throw InvalidInput(source + ": " + problem);
  };
  if (scans.size() != unit_factors.size() || scans.size() != scan_names.size())
    throw InvalidInput("check_fit_landmarks: " + std::to_string(scans.size()) + " scans, " +
                       std::to_string(unit_factors.size()) + " unit factors, " +
                       std::to_string(scan_names.size()) + " names");
  const size_t n = scans.size();
  if (given.empty()) fail("holds no landmark set");
  std::vector<std::string> notes;
  if (per_scan && given.size() != n)
    fail("has landmarks for " + std::to_string(given.size()) +
         " scans; postures mode needs one set per scan (" + std::to_string(n) + ")");
  if (!per_scan && given.size() > 1)
    notes.push_back("sequence mode uses the landmarks of the first frame only");
  const size_t used = per_scan ? n : 1;
  for (size_t i = 0; i < used && i < n; ++i) {
    // Landmarks in the scan's (wrong) unit: a file saying "m" but holding millimetres.
    const double f = unit_factors[i];
    const double h = length_along_body(given[i]);
    if (f != 1 && h * f > 0.2 && h * f < 2.5 && h > 2.5) {
      given[i] *= f;
      notes.push_back("landmarks of scan " + std::to_string(i) +
                      " were in the scan's units; converted");
    }
    // Left and right swapped would fit a body turned about (docs/FIT.md).
    if (landmarks_mirrored(given[i], ScanIndex(scans[i])))
      fail("the landmarks of scan " + std::to_string(i) + " (" + scan_names[i] +
           ") look mirrored: left and right are swapped (acromion, elbow, wrist, knee, ankle); "
           "swap each _l/_r pair");
  }
  return notes;
}

}  // namespace bodyshape
