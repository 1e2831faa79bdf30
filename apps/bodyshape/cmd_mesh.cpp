// `bodyshape mesh info MESH`: what a mesh file holds, as JSON (counts, bounding box, area,
// connected components, boundary loops, OBJ groups). Reading validates the file, so this is
// also the quick check of a mesh from elsewhere.
#include <algorithm>
#include <cctype>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/topology.h"
#include "commands.h"

namespace bodyshape::cli {
namespace {

nlohmann::json vec3(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

nlohmann::json mesh_info(const std::string& file, double scale) {
  std::string ext = std::filesystem::path(file).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const MeshReadOptions options{.scale = scale};
  ObjData obj;
  if (ext == ".obj") {
    obj = read_obj(file, options);
  } else {
    obj.mesh = read_mesh(file, options);  // IOError for an unknown extension
  }
  const Mesh& m = obj.mesh;

  nlohmann::json j;
  j["file"] = file;
  j["vertices"] = m.num_vertices();
  j["triangles"] = m.num_faces();
  j["has_normals"] = m.has_normals();
  j["has_colors"] = m.has_colors();
  const BoundingBox box = bounding_box(m.V);
  j["bounding_box"] = {
      {"min", vec3(box.min)}, {"max", vec3(box.max)}, {"extent", vec3(box.extent())}};
  j["surface_area"] = face_areas(m.V, m.F).sum();
  j["mean_edge_length"] = mean_edge_length(m.V, m.F);

  // connected_components gives isolated vertices a component each; report them apart.
  int count = 0;
  connected_components(m.F, m.num_vertices(), &count);
  std::vector<char> used(static_cast<std::size_t>(m.num_vertices()), 0);
  for (Eigen::Index i = 0; i < m.F.size(); ++i) used[static_cast<std::size_t>(m.F.data()[i])] = 1;
  const auto isolated = std::count(used.begin(), used.end(), char{0});
  j["components"] = count - isolated;
  j["isolated_vertices"] = isolated;

  std::vector<std::size_t> lengths;
  for (const auto& loop : boundary_loops(m.F)) lengths.push_back(loop.size());
  std::sort(lengths.begin(), lengths.end(), std::greater<>());
  j["boundary_loops"] = lengths.size();
  j["boundary_loop_lengths"] = lengths;

  if (ext == ".obj") {
    std::vector<long> per_group(obj.group_names.size(), 0);
    for (Eigen::Index t = 0; t < obj.face_group.size(); ++t) ++per_group[obj.face_group[t]];
    nlohmann::json groups = nlohmann::json::array();
    for (std::size_t g = 0; g < per_group.size(); ++g) {
      groups.push_back({{"name", obj.group_names[g]}, {"triangles", per_group[g]}});
    }
    j["groups"] = groups;
  }
  return j;
}

const CommandRegistrar kMesh(500, [](CLI::App& app) {
  auto* mesh = app.add_subcommand("mesh", "Inspect mesh files (OBJ, PLY)");
  mesh->require_subcommand(1);
  auto* info = mesh->add_subcommand(
      "info", "Print a mesh's counts, bounding box, components and boundary loops as JSON");
  struct Flags {
    std::string file;
    double scale = 1.0;
  };
  auto flags = std::make_shared<Flags>();
  info->add_option("MESH", flags->file, "Mesh file (.obj or .ply)")->required();
  info->add_option("--scale", flags->scale,
                   "Multiply coordinates by this positive factor on load (MakeHuman files: 0.1 "
                   "for metres)")
      ->capture_default_str()
      ->check(finite_range(1e-6, 1e6));
  info->callback([flags] { std::cout << mesh_info(flags->file, flags->scale).dump(2) << "\n"; });
});

}  // namespace
}  // namespace bodyshape::cli
