#include "bodyshape/synth/subject.h"

#include <algorithm>
#include <map>
#include <mutex>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

namespace fs = std::filesystem;

struct BodyFactory::Impl {
  fs::path dir;
  MakeHumanModel model;
  MakeHumanRig rig;
  SkinWeights collapsed;
  std::vector<std::pair<std::string, BvhMotion>> poses;
  mutable std::mutex mutex;
  mutable std::map<std::string, std::unique_ptr<ProxyFit>> proxies;

  explicit Impl(const fs::path& d)
      : dir(d),
        model(d),
        rig(read_makehuman_rig(d / "rigs/default.mhskel", d / "rigs/default_weights.mhw",
                               kMakeHumanVertexCount)),
        collapsed(collapse_weights(rig)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(d / "poses")) {
      if (e.path().extension() == ".bvh" && e.path().stem() != "tpose") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) poses.emplace_back(f.stem().string(), read_bvh(f));
    if (poses.empty()) throw IOError((d / "poses").string(), "no .bvh poses found");
  }
};

BodyFactory::BodyFactory(const fs::path& assets_dir) : impl_(std::make_unique<Impl>(assets_dir)) {}
BodyFactory::~BodyFactory() = default;
BodyFactory::BodyFactory(BodyFactory&&) noexcept = default;

const fs::path& BodyFactory::assets_dir() const {
  return impl_->dir;
}
const MakeHumanModel& BodyFactory::model() const {
  return impl_->model;
}
const MakeHumanRig& BodyFactory::rig() const {
  return impl_->rig;
}
const SkinWeights& BodyFactory::collapsed_weights() const {
  return impl_->collapsed;
}
const std::vector<std::pair<std::string, BvhMotion>>& BodyFactory::poses() const {
  return impl_->poses;
}

const ProxyFit& BodyFactory::proxy(const std::string& relative_path) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  auto& slot = impl_->proxies[relative_path];
  if (!slot) slot = std::make_unique<ProxyFit>(read_proxy(impl_->dir / relative_path));
  return *slot;
}

namespace {

std::string find_in_folder(const fs::path& root, const std::string& name, const std::string& ext,
                           const std::string& what) {
  const fs::path folder = root / name;
  if (fs::is_directory(folder)) {
    const fs::path exact = folder / (name + ext);
    if (fs::exists(exact)) return fs::relative(exact, root.parent_path()).string();
    for (const auto& e : fs::directory_iterator(folder)) {
      if (e.path().extension() == ext) return fs::relative(e.path(), root.parent_path()).string();
    }
  }
  std::vector<std::string> known;
  if (fs::is_directory(root)) {
    for (const auto& e : fs::directory_iterator(root)) {
      if (e.is_directory()) known.push_back(e.path().filename().string());
    }
  }
  std::sort(known.begin(), known.end());
  std::string list;
  for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
  throw InvalidInput("unknown " + what + " \"" + name + "\" (known: " + list + ")");
}

// The 18 joints of DESIGN §3 as (MakeHuman bone, tail?) — the joint moves rigidly with that bone.
struct JointSource {
  const char* bone;
  bool tail;
};
constexpr JointSource kJointSources[kNumJoints] = {
    {"spine05", false},      {"spine03", false},      {"neck01", false},  {"head", true},
    {"upperleg01.L", false}, {"lowerleg01.L", false}, {"foot.L", false},  {"foot.L", true},
    {"upperleg01.R", false}, {"lowerleg01.R", false}, {"foot.R", false},  {"foot.R", true},
    {"upperarm01.L", false}, {"lowerarm01.L", false}, {"wrist.L", false}, {"upperarm01.R", false},
    {"lowerarm01.R", false}, {"wrist.R", false}};

int required_bone(const MakeHumanRig& rig, const char* name) {
  const int b = rig.find_bone(name);
  if (b < 0) throw InvalidInput(std::string("MakeHuman rig has no bone ") + name);
  return b;
}

}  // namespace

std::string BodyFactory::clothes_path(const std::string& name) const {
  return find_in_folder(impl_->dir / "clothes", name, ".mhclo", "clothes");
}

std::string BodyFactory::proxy_path(const std::string& name) const {
  return find_in_folder(impl_->dir / "proxymeshes", name, ".proxy", "proxy");
}

Subject make_subject(const BodyFactory& factory, const ShapeParameters& parameters) {
  Subject s;
  s.parameters = parameters;
  s.rest = factory.model().shape(parameters);
  s.rig_rest = makehuman_rest(factory.rig(), s.rest);
  for (int j = 0; j < kNumJoints; ++j) {
    const int b = required_bone(factory.rig(), kJointSources[j].bone);
    s.skeleton.joints.row(j) =
        kJointSources[j].tail ? s.rig_rest.tail.row(b) : s.rig_rest.head.row(b);
  }
  return s;
}

SubjectPose standard_pose(const BodyFactory& factory) {
  return {makehuman_identity_pose(factory.rig()), "standard"};
}

SubjectPose library_pose(const BodyFactory& factory, const Subject& subject, int index) {
  const auto& poses = factory.poses();
  if (index < 0 || index >= static_cast<int>(poses.size())) {
    throw InvalidInput("pose library index " + std::to_string(index) + " out of range");
  }
  const auto& [name, motion] = poses[static_cast<size_t>(index)];
  return {makehuman_pose_from_bvh(motion, factory.rig(), subject.rig_rest), "bvh:" + name};
}

SubjectPose random_pose(const BodyFactory& factory, const Subject& subject, std::mt19937_64& rng,
                        const PostureSamplingOptions& options) {
  // The penetration test runs on the body with 17-bone skinning (cheap and close enough to the
  // MakeHuman skinning for "is a hand inside the torso").
  const Vertices body_rest = subject.rest.topRows(kMakeHumanBodyVertexCount);
  const SkinWeights w = factory.collapsed_weights().topRows(kMakeHumanBodyVertexCount);
  const TorsoPenetrationCheck check(body_rest, factory.model().body_faces(), w);
  auto pose17 = [&](const Posture& p) {
    return skin_vertices(body_rest, w, bone_transforms(subject.skeleton, p));
  };
  const PostureSampleResult r =
      sample_posture_without_penetration(subject.skeleton, check, pose17, rng, options);
  return {makehuman_pose_from_posture(factory.rig(), subject.skeleton, r.posture),
          r.accepted ? "random" : "random(penetrating)"};
}

PosedSubject pose_subject(const BodyFactory& factory, const Subject& subject,
                          const MakeHumanPose& pose, Skinning skinning) {
  PosedSubject p;
  p.transforms = makehuman_bone_transforms(factory.rig(), subject.rig_rest, pose);
  p.skinning = skinning;
  p.V = skin_vertices(subject.rest, factory.rig().weights, p.transforms, skinning);
  for (int j = 0; j < kNumJoints; ++j) {
    const int b = required_bone(factory.rig(), kJointSources[j].bone);
    const Eigen::Vector3d x =
        (kJointSources[j].tail ? subject.rig_rest.tail.row(b) : subject.rig_rest.head.row(b))
            .transpose();
    p.joints.row(j) = (p.transforms[static_cast<size_t>(b)] * x).transpose();
  }
  return p;
}

Mesh body_of(const BodyFactory& factory, const Vertices& all_vertices) {
  Mesh m;
  m.V = all_vertices.topRows(kMakeHumanBodyVertexCount);
  m.F = factory.model().body_faces();
  return m;
}

Mesh posed_proxy(const BodyFactory& factory, const ProxyFit& fit, const Subject& subject,
                 const PosedSubject& posed) {
  Mesh m = fit_proxy_mesh(fit, subject.rest);
  const SkinWeights w = interpolate_weights(fit, factory.rig().weights);
  m.V = skin_vertices(m.V, w, posed.transforms, posed.skinning);
  m.N.resize(0, 3);
  return m;
}

RiggedTemplate subject_template(const BodyFactory& factory, const Subject& subject,
                                const std::string& resolution) {
  RiggedTemplate t;
  t.skeleton = subject.skeleton;
  const TemplateLandmarks& lm = hm08_landmarks();
  if (resolution == "full") {
    t.V = subject.rest.topRows(kMakeHumanBodyVertexCount);
    t.F = factory.model().body_faces();
    t.weights = factory.collapsed_weights().topRows(kMakeHumanBodyVertexCount);
    t.landmark_vertex = lm.vertex;
    return t;
  }
  const std::string prefix = "proxy:";
  if (resolution.rfind(prefix, 0) != 0) {
    throw InvalidInput("resolution must be \"full\" or \"proxy:NAME\", not \"" + resolution + "\"");
  }
  const ProxyFit& fit = factory.proxy(factory.proxy_path(resolution.substr(prefix.size())));
  const Mesh m = fit_proxy_mesh(fit, subject.rest);
  t.V = m.V;
  t.F = m.F;
  t.weights = interpolate_weights(fit, factory.collapsed_weights());
  // Proxy landmarks: the proxy vertex nearest to each hm08 landmark on the neutral base body,
  // so they are the same for every subject (topology data, not shape dependent).
  const Mesh base_fit = fit_proxy_mesh(fit, factory.model().base_mesh().V);
  for (int k = 0; k < kNumLandmarks; ++k) {
    const Eigen::RowVector3d p =
        factory.model().base_mesh().V.row(lm.vertex[static_cast<size_t>(k)]);
    Eigen::Index best = 0;
    (base_fit.V.rowwise() - p).rowwise().squaredNorm().minCoeff(&best);
    t.landmark_vertex[static_cast<size_t>(k)] = static_cast<int>(best);
  }
  return t;
}

}  // namespace bodyshape
