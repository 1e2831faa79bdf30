// Posing one full-resolution MakeHuman body (19158 vertices): the 163-bone rig with a BVH pose
// and a random 17-bone posture, and 17-bone linear blend skinning.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <random>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/bone_heat.h"
#include "bodyshape/skeleton/bvh.h"
#include "bodyshape/skeleton/makehuman_rig.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "bodyshape/synth/makehuman.h"

namespace {

using namespace bodyshape;

std::filesystem::path assets() {
  if (const char* env = std::getenv("BODYSHAPE_ASSETS"); env && *env) return env;
  return std::filesystem::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman";
}

struct Data {
  Vertices V;
  MakeHumanRig rig;
  Skeleton skeleton;
  SkinWeights w17;
  BvhMotion pose;
};

const Data& data() {
  static const Data d = [] {
    Data x;
    x.V = read_base_body(assets()).mesh.V;
    x.rig = read_makehuman_rig(assets() / "rigs" / "default.mhskel",
                               assets() / "rigs" / "default_weights.mhw", x.V.rows());
    x.skeleton = makehuman_skeleton(x.rig, x.V);
    x.w17 = collapse_weights(x.rig);
    x.pose = read_bvh(assets() / "poses" / "run01.bvh");
    return x;
  }();
  return d;
}

// Rest frames from the shaped body + BVH retargeting + 163 transforms + LBS.
void BM_PoseFullBodyWithBvh(benchmark::State& state) {
  const Data& d = data();
  for (auto _ : state) {
    const MakeHumanRest rest = makehuman_rest(d.rig, d.V);
    const MakeHumanPose pose = makehuman_pose_from_bvh(d.pose, d.rig, rest);
    Vertices v = skin_vertices(d.V, d.rig.weights, makehuman_bone_transforms(d.rig, rest, pose));
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_PoseFullBodyWithBvh)->Unit(benchmark::kMillisecond);

void BM_PoseFullBodyWithPosture(benchmark::State& state) {
  const Data& d = data();
  std::mt19937_64 rng(1);
  const Posture p = sample_posture(d.skeleton, rng);
  for (auto _ : state) {
    Vertices v = pose_makehuman(d.rig, d.V, makehuman_pose_from_posture(d.rig, d.skeleton, p));
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_PoseFullBodyWithPosture)->Unit(benchmark::kMillisecond);

void BM_Skin17Bones(benchmark::State& state) {
  const Data& d = data();
  std::mt19937_64 rng(1);
  const Posture p = sample_posture(d.skeleton, rng);
  for (auto _ : state) {
    Vertices v = skin_vertices(d.V, d.w17, bone_transforms(d.skeleton, p));
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_Skin17Bones)->Unit(benchmark::kMillisecond);

void BM_TorsoPenetrationCount(benchmark::State& state) {
  const Data& d = data();
  const Faces F = read_base_body(assets()).body_faces;
  const TorsoPenetrationCheck check(d.V, F, d.w17);
  std::mt19937_64 rng(2);
  const Vertices posed =
      skin_vertices(d.V, d.w17, bone_transforms(d.skeleton, sample_posture(d.skeleton, rng)));
  for (auto _ : state) benchmark::DoNotOptimize(check.count_inside(posed));
}
BENCHMARK(BM_TorsoPenetrationCount)->Unit(benchmark::kMillisecond);

// Bone-heat skinning weights (Baran & Popović 2007) of the full-resolution body (13380
// vertices): distances, Embree visibility rays, one sparse LDLT, 17 solves.
void BM_BoneHeatFullBody(benchmark::State& state) {
  const Data& d = data();
  const Faces F = read_base_body(assets()).body_faces;
  const Vertices V = d.V.topRows(13380);
  for (auto _ : state) {
    BoneHeatResult r = bone_heat_weights(V, F, d.skeleton);
    benchmark::DoNotOptimize(r.weights.valuePtr());
  }
}
BENCHMARK(BM_BoneHeatFullBody)->Unit(benchmark::kMillisecond);

}  // namespace
