// Generated dressed scans with their ground truth (DESIGN §9), as `bodyshape synth scan` and
// `bodyshape synth sequence` write them, returned as arrays: synth_scan(), synth_sequence().
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <atomic>
#include <optional>
#include <random>

#include "bindings.h"
#include "bodyshape/core/error.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/synth/subject.h"
#include "convert.h"

namespace bodyshape::py {

namespace {

namespace fs = std::filesystem;

/// A generated scan set read back into memory.
struct ScanSetData {
  std::optional<std::string> dir;  ///< where the files are (None: a removed temporary folder)
  std::string resolution;
  std::vector<std::string> scan_files;
  std::vector<Mesh> scans, clean_scans, truth_bodies;
  std::vector<LandmarkPositions> landmarks;
  Mesh body_standard;
  Measurements truth;
};

// The options shared by both generators.
struct SynthArgs {
  std::optional<fs::path> out;
  std::uint64_t seed = 1;
  std::vector<std::string> clothes;
  std::string noise, resolution;
  double voxel = 0.005;
  int decimate = 0;
  std::optional<fs::path> assets;
};

// A fresh folder under the system temp folder for a scan set nobody asked to keep.
fs::path temporary_folder() {
  static std::atomic<unsigned> counter{0};
  std::random_device rd;
  const fs::path base = fs::temp_directory_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const fs::path p = base / ("bodyshape-py-" + std::to_string(rd()) + "-" +
                               std::to_string(counter.fetch_add(1)));
    if (fs::create_directory(p)) return p;
  }
  throw IOError(base.string(), "cannot create a temporary folder");
}

ScanSetData read_back(const fs::path& dir) {
  const ScanSetFiles files = read_scan_set(dir);
  ScanSetData d;
  d.resolution = files.resolution;
  for (const fs::path& p : files.scans) {
    d.scans.push_back(read_mesh(p));
    d.scan_files.push_back(p.string());
  }
  d.clean_scans = read_meshes(files.clean_scans);
  d.truth_bodies = read_meshes(files.truth_bodies);
  d.body_standard = read_mesh(files.body_standard);
  d.landmarks = files.landmarks;
  d.truth = files.truth;
  return d;
}

// Runs a generator into `out` (or a temporary folder removed afterwards) without the GIL.
template <class Generate>
ScanSetData generate(const SynthArgs& a, Generate&& run) {
  if (!(a.voxel >= 0.001 && a.voxel <= 0.05))
    throw InvalidInput("voxel: expected metres in [0.001, 0.05], got " + std::to_string(a.voxel));
  if (a.decimate != 0 && !(a.decimate >= 100 && a.decimate <= 10000000))
    throw InvalidInput("decimate: expected 0 or a vertex count in [100, 10000000], got " +
                       std::to_string(a.decimate));
  pyb::gil_scoped_release release;
  const fs::path dir = a.out ? *a.out : temporary_folder();
  ScanSetOptions o;
  o.out = dir;
  o.seed = a.seed;
  o.clothes = a.clothes;
  o.noise = a.noise;
  o.resolution = a.resolution;
  o.scanner.voxel_size = a.voxel;
  o.scanner.max_vertices = a.decimate;
  AssetsOptions ao;
  if (a.assets) ao.dir = *a.assets;
  ScanSetData d;
  try {
    const BodyFactory factory(assets_dir(ao));
    run(factory, o);
    d = read_back(dir);
  } catch (...) {
    if (!a.out) fs::remove_all(dir);
    throw;
  }
  if (a.out)
    d.dir = dir.string();
  else
    fs::remove_all(dir);
  return d;
}

pyb::list meshes(const std::vector<Mesh>& ms) {
  pyb::list l;
  for (const Mesh& m : ms) l.append(mesh_to_python(m));
  return l;
}

const char* kCommonDoc =
    "seed: subject, postures and noise (deterministic for a seed).\n"
    "clothes: garment folder names of the assets, e.g. ['male_casualsuit01', 'shoes03'] "
    "(empty: minimal clothing, the bare body).\n"
    "noise: noise spec, e.g. 'gaussian=0.01,outliers=0.02,holes=5' ('' = none).\n"
    "resolution: topology of the truth bodies, 'full' (hm08, 13380 vertices) or 'proxy:NAME'.\n"
    "voxel: scanner resolution (TSDF voxel size), metres, in [0.001, 0.05].\n"
    "decimate: every scan decimated to at most this many vertices (quadric edge collapse), as "
    "a capture system exports them; 0 = the fused scans, else in [100, 10000000].\n"
    "out: folder to write scans/ and truth/ into, as the CLI does (None: a temporary folder, "
    "removed).\n"
    "assets: MakeHuman assets folder (None: the search of `bodyshape assets`).\n"
    "Returns a ScanSet. Releases the GIL.";

}  // namespace

void bind_synth(pyb::module_& m) {
  pyb::class_<ScanSetData>(m, "ScanSet",
                           "Generated dressed scans with their ground truth (DESIGN §9). Meshes "
                           "are (V, F) pairs: V (n, 3) float64 metres, F (m, 3) int32.")
      .def_readonly("dir", &ScanSetData::dir, "The folder written (None if temporary).")
      .def_readonly("resolution", &ScanSetData::resolution, "Topology of the truth bodies.")
      .def_readonly("scan_files", &ScanSetData::scan_files,
                    "The scans' files (scans/NNN.ply; gone if dir is None).")
      .def_property_readonly(
          "scans", [](const ScanSetData& d) { return meshes(d.scans); },
          "list of (V, F): the scans, noisy if noise was asked.")
      .def_property_readonly(
          "clean_scans", [](const ScanSetData& d) { return meshes(d.clean_scans); },
          "list of (V, F): the scans before noise (empty without noise).")
      .def_property_readonly(
          "truth_bodies", [](const ScanSetData& d) { return meshes(d.truth_bodies); },
          "list of (V, F): the true body under the clothes in each scan, in `resolution`.")
      .def_property_readonly(
          "landmarks",
          [](const ScanSetData& d) {
            pyb::list l;
            for (const LandmarkPositions& p : d.landmarks) l.append(landmarks_to_python(p));
            return l;
          },
          "list of dict name -> (3,) float64, metres: the true landmarks on each scan.")
      .def_property_readonly(
          "body_standard", [](const ScanSetData& d) { return mesh_to_python(d.body_standard); },
          "(V, F): the true body in the standard posture (hm08 body).")
      .def_property_readonly(
          "measurements", [](const ScanSetData& d) { return measurements_to_python(d.truth); },
          "{'height', 'chest', 'waist', 'hip'} of the true body, metres.")
      .def("__repr__", [](const ScanSetData& d) {
        return "<bodyshape.ScanSet " + std::to_string(d.scans.size()) + " scans, " + d.resolution +
               ">";
      });

  m.def(
      "synth_scan",
      [](int postures, std::uint64_t seed, const std::vector<std::string>& clothes,
         const std::string& noise, const std::string& resolution, double voxel, int decimate,
         const std::optional<fs::path>& out, const std::optional<fs::path>& assets) {
        if (postures < 1 || postures > 100)
          throw InvalidInput("postures: expected 1 to 100 scans, got " + std::to_string(postures));
        const SynthArgs a{out, seed, clothes, noise, resolution, voxel, decimate, assets};
        return generate(a, [postures](const BodyFactory& f, const ScanSetOptions& o) {
          generate_scan_set(f, postures, o);
        });
      },
      pyb::arg("postures") = 1, pyb::kw_only(), pyb::arg("seed") = 1,
      pyb::arg("clothes") = std::vector<std::string>{}, pyb::arg("noise") = "",
      pyb::arg("resolution") = "full", pyb::arg("voxel") = 0.005, pyb::arg("decimate") = 0,
      pyb::arg("out") = pyb::none(), pyb::arg("assets") = pyb::none(),
      (std::string("synth_scan(postures=1, *, seed=1, clothes=[], noise='', resolution='full', "
                   "voxel=0.005, decimate=0, out=None, assets=None) -> ScanSet\n\n"
                   "Static scans of one generated subject in `postures` postures (posture 0 "
                   "the standard one), as `bodyshape synth scan`.\n") +
       kCommonDoc)
          .c_str());

  m.def(
      "synth_sequence",
      [](const std::string& motion, int frames, int max_frames, std::uint64_t seed,
         const std::vector<std::string>& clothes, const std::string& noise,
         const std::string& resolution, double voxel, int decimate,
         const std::optional<fs::path>& out, const std::optional<fs::path>& assets) {
        const Motion mo = parse_motion(motion);
        if (frames < 1 || frames > 10000)
          throw InvalidInput("frames: expected 1 to 10000, got " + std::to_string(frames));
        if (max_frames < 0)
          throw InvalidInput("max_frames: expected >= 0, got " + std::to_string(max_frames));
        const SynthArgs a{out, seed, clothes, noise, resolution, voxel, decimate, assets};
        return generate(a, [mo, frames, max_frames](const BodyFactory& f, ScanSetOptions o) {
          o.max_frames = max_frames;
          generate_sequence(f, mo, frames, o);
        });
      },
      pyb::arg("motion") = "squat", pyb::arg("frames") = 31, pyb::kw_only(),
      pyb::arg("max_frames") = 0, pyb::arg("seed") = 1,
      pyb::arg("clothes") = std::vector<std::string>{}, pyb::arg("noise") = "",
      pyb::arg("resolution") = "full", pyb::arg("voxel") = 0.005, pyb::arg("decimate") = 0,
      pyb::arg("out") = pyb::none(), pyb::arg("assets") = pyb::none(),
      (std::string("synth_sequence(motion='squat', frames=31, *, max_frames=0, seed=1, "
                   "clothes=[], noise='', resolution='full', voxel=0.005, decimate=0, "
                   "out=None, assets=None) -> ScanSet\n\n"
                   "A motion sequence of scans of one generated subject, as `bodyshape synth "
                   "sequence`: motion 'squat' (the paper's), 'walk', 'kick' or 'dance', timed "
                   "for `frames` frames; max_frames > 0 keeps only the first ones.\n") +
       kCommonDoc)
          .c_str());
}

}  // namespace bodyshape::py
