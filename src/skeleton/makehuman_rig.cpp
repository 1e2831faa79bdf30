#include "bodyshape/skeleton/makehuman_rig.h"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <unordered_map>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"

namespace bodyshape {

using nlohmann::json;

int MakeHumanRig::find_bone(std::string_view name) const {
  for (int b = 0; b < num_bones(); ++b) {
    if (bone_names[b] == name) return b;
  }
  return -1;
}

namespace {

json parse_json(const std::filesystem::path& path) {
  const std::string text = read_text_file(path);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw IOError(path.string(), std::string("invalid JSON: ") + e.what());
  }
}

const json& field(const json& obj, const char* key, const std::filesystem::path& path,
                  const std::string& where) {
  if (!obj.is_object() || !obj.contains(key)) {
    throw IOError(path.string(), "missing field \"" + std::string(key) + "\"" + where);
  }
  return obj.at(key);
}

}  // namespace

MakeHumanRig read_makehuman_rig(const std::filesystem::path& mhskel,
                                const std::filesystem::path& mhw, Eigen::Index num_vertices) {
  MakeHumanRig rig;
  rig.num_vertices = num_vertices;
  const json skel = parse_json(mhskel);
  const std::string file = mhskel.string();

  // Joints: name → vertex list.
  const json& joints = field(skel, "joints", mhskel, "");
  if (!joints.is_object() || joints.empty())
    throw IOError(file, "\"joints\" is not a non-empty object");
  std::unordered_map<std::string, int> joint_id;
  for (auto it = joints.begin(); it != joints.end(); ++it) {
    if (!it->is_array() || it->empty()) {
      throw IOError(file, "joint \"" + it.key() + "\" has no vertex list");
    }
    std::vector<int> verts;
    for (const json& v : *it) {
      if (!v.is_number_integer() || v.get<long long>() < 0 || v.get<long long>() >= num_vertices) {
        throw IOError(file, "joint \"" + it.key() + "\": vertex " + v.dump() +
                                " out of range [0, " + std::to_string(num_vertices) + ")");
      }
      verts.push_back(v.get<int>());
    }
    joint_id[it.key()] = static_cast<int>(rig.joint_names.size());
    rig.joint_names.push_back(it.key());
    rig.joint_vertices.push_back(std::move(verts));
  }
  auto joint = [&](const std::string& name, const std::string& bone) {
    auto it = joint_id.find(name);
    if (it == joint_id.end())
      throw IOError(file, "bone \"" + bone + "\": unknown joint \"" + name + "\"");
    return it->second;
  };

  const json planes = skel.contains("planes") ? skel.at("planes") : json::object();

  // Bones: order depth-first from the root, children in file order.
  const json& bones = field(skel, "bones", mhskel, "");
  if (!bones.is_object() || bones.empty())
    throw IOError(file, "\"bones\" is not a non-empty object");
  std::vector<std::string> names;
  std::map<std::string, std::vector<std::string>> children;
  std::string root;
  for (auto it = bones.begin(); it != bones.end(); ++it) {
    names.push_back(it.key());
    const json& p = it->contains("parent") ? it->at("parent") : json();
    if (p.is_null()) {
      if (!root.empty())
        throw IOError(file, "two root bones: \"" + root + "\" and \"" + it.key() + "\"");
      root = it.key();
    } else if (!p.is_string() || !bones.contains(p.get<std::string>())) {
      throw IOError(file, "bone \"" + it.key() + "\": unknown parent " + p.dump());
    } else {
      children[p.get<std::string>()].push_back(it.key());
    }
  }
  if (root.empty()) throw IOError(file, "no root bone (a bone with parent null)");
  std::unordered_map<std::string, int> bone_id;
  std::vector<std::pair<std::string, int>> stack = {{root, -1}};
  while (!stack.empty()) {
    auto [name, parent] = stack.back();
    stack.pop_back();
    const int id = static_cast<int>(rig.bone_names.size());
    bone_id[name] = id;
    rig.bone_names.push_back(name);
    rig.parent.push_back(parent);
    const auto& ch = children[name];
    for (auto c = ch.rbegin(); c != ch.rend(); ++c) stack.push_back({*c, id});
  }
  if (rig.bone_names.size() != names.size()) {
    throw IOError(file, "bone hierarchy is not a tree: " +
                            std::to_string(names.size() - rig.bone_names.size()) +
                            " bones are not reachable from the root \"" + root + "\"");
  }
  const int nb = rig.num_bones();
  rig.head.resize(nb);
  rig.tail.resize(nb);
  rig.plane.assign(nb, {-1, -1, -1});
  for (int b = 0; b < nb; ++b) {
    const std::string& name = rig.bone_names[b];
    const json& def = bones.at(name);
    const json& h = field(def, "head", mhskel, " in bone \"" + name + "\"");
    const json& t = field(def, "tail", mhskel, " in bone \"" + name + "\"");
    if (!h.is_string() || !t.is_string())
      throw IOError(file, "bone \"" + name + "\": head/tail must be joint names");
    rig.head[b] = joint(h.get<std::string>(), name);
    rig.tail[b] = joint(t.get<std::string>(), name);
    if (def.contains("rotation_plane") && def.at("rotation_plane").is_string()) {
      const std::string pname = def.at("rotation_plane").get<std::string>();
      if (!planes.contains(pname) || !planes.at(pname).is_array() || planes.at(pname).size() != 3) {
        throw IOError(file, "bone \"" + name + "\": rotation plane \"" + pname +
                                "\" is not a list of 3 joints in \"planes\"");
      }
      for (int k = 0; k < 3; ++k) {
        const json& j = planes.at(pname)[k];
        if (!j.is_string())
          throw IOError(file, "plane \"" + pname + "\": joint names must be strings");
        rig.plane[b][k] = joint(j.get<std::string>(), name);
      }
    }
  }

  // Weights: per bone a list of [vertex, weight].
  const json wfile = parse_json(mhw);
  const std::string wname = mhw.string();
  const json& weights = field(wfile, "weights", mhw, "");
  if (!weights.is_object()) throw IOError(wname, "\"weights\" is not an object");
  std::vector<Eigen::Triplet<double>> triplets;
  for (auto it = weights.begin(); it != weights.end(); ++it) {
    auto b = bone_id.find(it.key());
    if (b == bone_id.end()) throw IOError(wname, "weights for unknown bone \"" + it.key() + "\"");
    if (!it->is_array()) throw IOError(wname, "bone \"" + it.key() + "\": weights are not a list");
    for (const json& pair : *it) {
      if (!pair.is_array() || pair.size() != 2 || !pair[0].is_number_integer() ||
          !pair[1].is_number()) {
        throw IOError(
            wname, "bone \"" + it.key() + "\": entry " + pair.dump() + " is not [vertex, weight]");
      }
      const long long v = pair[0].get<long long>();
      const double w = pair[1].get<double>();
      if (v < 0 || v >= num_vertices) {
        throw IOError(wname, "bone \"" + it.key() + "\": vertex " + std::to_string(v) +
                                 " out of range [0, " + std::to_string(num_vertices) + ")");
      }
      if (!std::isfinite(w) || w < 0) {
        throw IOError(wname, "bone \"" + it.key() + "\": weight " + pair[1].dump() +
                                 " is not finite and >= 0");
      }
      if (w > 0) triplets.emplace_back(static_cast<int>(v), b->second, w);
    }
  }
  SkinWeights W(num_vertices, nb);
  W.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates
  // Normalise rows; a vertex without weights goes to the root with weight 1 (MakeHuman).
  Eigen::VectorXd total = Eigen::VectorXd::Zero(num_vertices);
  for (Eigen::Index r = 0; r < W.outerSize(); ++r) {
    for (SkinWeights::InnerIterator it(W, r); it; ++it) total(r) += it.value();
  }
  std::vector<Eigen::Triplet<double>> normalised;
  normalised.reserve(static_cast<size_t>(W.nonZeros()) + 16);
  for (Eigen::Index r = 0; r < W.outerSize(); ++r) {
    if (total(r) == 0.0) {
      normalised.emplace_back(static_cast<int>(r), 0, 1.0);
      continue;
    }
    for (SkinWeights::InnerIterator it(W, r); it; ++it) {
      normalised.emplace_back(static_cast<int>(r), static_cast<int>(it.col()),
                              it.value() / total(r));
    }
  }
  rig.weights.resize(num_vertices, nb);
  rig.weights.setFromTriplets(normalised.begin(), normalised.end());
  return rig;
}

PointRows makehuman_joint_positions(const MakeHumanRig& rig, const Vertices& V) {
  if (V.rows() < rig.num_vertices) {
    throw InvalidInput("makehuman_joint_positions: " + std::to_string(V.rows()) +
                       " vertices, the rig needs " + std::to_string(rig.num_vertices));
  }
  PointRows J(static_cast<Eigen::Index>(rig.joint_names.size()), 3);
  for (size_t j = 0; j < rig.joint_vertices.size(); ++j) {
    Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
    for (int v : rig.joint_vertices[j]) sum += V.row(v);
    J.row(static_cast<Eigen::Index>(j)) = sum / static_cast<double>(rig.joint_vertices[j].size());
  }
  return J;
}

MakeHumanRest makehuman_rest(const MakeHumanRig& rig, const Vertices& V) {
  const PointRows J = makehuman_joint_positions(rig, V);
  const int nb = rig.num_bones();
  MakeHumanRest rest;
  rest.head.resize(nb, 3);
  rest.tail.resize(nb, 3);
  rest.frame.resize(nb);
  for (int b = 0; b < nb; ++b) {
    const Eigen::Vector3d h = J.row(rig.head[b]).transpose();
    const Eigen::Vector3d t = J.row(rig.tail[b]).transpose();
    rest.head.row(b) = h.transpose();
    rest.tail.row(b) = t.transpose();
    // MakeHuman get_normal: n = normalize((p3 − p2) × (p2 − p1)), +Y when absent/degenerate.
    Eigen::Vector3d n(0, 1, 0);
    if (rig.plane[b][0] >= 0) {
      const Eigen::Vector3d p1 = J.row(rig.plane[b][0]).transpose();
      const Eigen::Vector3d p2 = J.row(rig.plane[b][1]).transpose();
      const Eigen::Vector3d p3 = J.row(rig.plane[b][2]).transpose();
      const Eigen::Vector3d c = (p3 - p2).normalized().cross((p2 - p1).normalized());
      if (c.norm() > 1e-5) n = c.normalized();
    }
    // MakeHuman getMatrix: y along the bone, z = normalize(n × y), x = normalize(y × z).
    Eigen::Vector3d y = t - h;
    y = y.norm() > 0 ? y.normalized() : Eigen::Vector3d(0, 1, 0);
    Eigen::Vector3d z = n.cross(y);
    if (z.norm() < 1e-9) z = y.unitOrthogonal();  // normal along the bone: any perpendicular
    z.normalize();
    const Eigen::Vector3d x = y.cross(z).normalized();
    rest.frame[b].col(0) = x;
    rest.frame[b].col(1) = y;
    rest.frame[b].col(2) = z;
  }
  return rest;
}

MakeHumanPose makehuman_identity_pose(const MakeHumanRig& rig) {
  MakeHumanPose pose;
  pose.rotation.assign(static_cast<size_t>(rig.num_bones()), Eigen::Matrix3d::Identity());
  return pose;
}

Eigen::Matrix3d local_to_world_rotation(const MakeHumanRest& rest, int bone,
                                        const Eigen::Matrix3d& local) {
  const Eigen::Matrix3d& F = rest.frame.at(static_cast<size_t>(bone));
  return F * local * F.transpose();
}

BoneTransforms makehuman_bone_transforms(const MakeHumanRig& rig, const MakeHumanRest& rest,
                                         const MakeHumanPose& pose) {
  const int nb = rig.num_bones();
  if (static_cast<int>(pose.rotation.size()) != nb) {
    throw InvalidInput("makehuman_bone_transforms: pose has " +
                       std::to_string(pose.rotation.size()) + " rotations for " +
                       std::to_string(nb) + " bones");
  }
  BoneTransforms B(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    const Eigen::Vector3d h = rest.head.row(b).transpose();
    const Eigen::Matrix3d& R = pose.rotation[static_cast<size_t>(b)];
    Eigen::Affine3d local = Eigen::Affine3d::Identity();
    local.linear() = R;
    local.translation() = h - R * h;  // T(h)·R·T(−h)
    B[static_cast<size_t>(b)] =
        (rig.parent[b] < 0 ? pose.global : B[static_cast<size_t>(rig.parent[b])]) * local;
  }
  return B;
}

Vertices pose_makehuman(const MakeHumanRig& rig, const Vertices& V, const MakeHumanPose& pose) {
  const MakeHumanRest rest = makehuman_rest(rig, V);
  return skin_vertices(V, rig.weights, makehuman_bone_transforms(rig, rest, pose));
}

// ---- Collapse (DESIGN §3). ----

namespace {

// The bones DESIGN §3 lists explicitly; every other bone takes its nearest listed ancestor.
std::vector<std::pair<std::string, int>> listed_bones() {
  std::vector<std::pair<std::string, int>> list = {
      {"root", bone::kLowerBack},     {"spine05", bone::kLowerBack},  {"spine04", bone::kLowerBack},
      {"spine03", bone::kUpperBack},  {"spine02", bone::kUpperBack},  {"spine01", bone::kUpperBack},
      {"breast.L", bone::kUpperBack}, {"breast.R", bone::kUpperBack}, {"neck01", bone::kHead},
      {"neck02", bone::kHead},        {"neck03", bone::kHead},        {"head", bone::kHead}};
  const struct {
    const char* suffix;
    int clavicle, upperarm, forearm, hip, thigh, shin, foot;
  } sides[] = {{".L", bone::kClavicleL, bone::kUpperarmL, bone::kForearmL, bone::kHipL,
                bone::kThighL, bone::kShinL, bone::kFootL},
               {".R", bone::kClavicleR, bone::kUpperarmR, bone::kForearmR, bone::kHipR,
                bone::kThighR, bone::kShinR, bone::kFootR}};
  for (const auto& s : sides) {
    const std::string x = s.suffix;
    for (auto [n, b] :
         std::initializer_list<std::pair<const char*, int>>{{"pelvis", s.hip},
                                                            {"upperleg01", s.thigh},
                                                            {"upperleg02", s.thigh},
                                                            {"lowerleg01", s.shin},
                                                            {"lowerleg02", s.shin},
                                                            {"foot", s.foot},
                                                            {"clavicle", s.clavicle},
                                                            {"shoulder01", s.clavicle},
                                                            {"upperarm01", s.upperarm},
                                                            {"upperarm02", s.upperarm},
                                                            {"lowerarm01", s.forearm},
                                                            {"lowerarm02", s.forearm},
                                                            {"wrist", s.forearm}}) {
      list.emplace_back(n + x, b);
    }
  }
  return list;
}

int required_bone(const MakeHumanRig& rig, const std::string& name) {
  const int b = rig.find_bone(name);
  if (b < 0) throw InvalidInput("MakeHuman rig: bone \"" + name + "\" (DESIGN §3) is missing");
  return b;
}

}  // namespace

std::vector<int> collapse_bone_map(const MakeHumanRig& rig) {
  std::vector<int> map(static_cast<size_t>(rig.num_bones()), -1);
  for (const auto& [name, b] : listed_bones())
    map[static_cast<size_t>(required_bone(rig, name))] = b;
  // Parents precede children, so one pass inherits the nearest listed ancestor.
  for (int b = 0; b < rig.num_bones(); ++b) {
    if (map[b] < 0) {
      if (rig.parent[b] < 0) throw InvalidInput("MakeHuman rig: the root bone is not \"root\"");
      map[b] = map[static_cast<size_t>(rig.parent[b])];
    }
  }
  return map;
}

Skeleton makehuman_skeleton(const MakeHumanRig& rig, const Vertices& V) {
  const PointRows J = makehuman_joint_positions(rig, V);
  auto head = [&](const std::string& n) -> Eigen::RowVector3d {
    return J.row(rig.head[static_cast<size_t>(required_bone(rig, n))]);
  };
  auto tail = [&](const std::string& n) -> Eigen::RowVector3d {
    return J.row(rig.tail[static_cast<size_t>(required_bone(rig, n))]);
  };
  Skeleton s;
  s.joints.row(joint::kHips) = head("spine05");
  s.joints.row(joint::kBack) = head("spine03");
  s.joints.row(joint::kShoulders) = head("neck01");
  s.joints.row(joint::kHead) = tail("head");
  const struct {
    const char* x;
    int thigh, knee, ankle, foot, shoulder, elbow, hand;
  } sides[] = {{".L", joint::kThighL, joint::kKneeL, joint::kAnkleL, joint::kFootL,
                joint::kShoulderL, joint::kElbowL, joint::kHandL},
               {".R", joint::kThighR, joint::kKneeR, joint::kAnkleR, joint::kFootR,
                joint::kShoulderR, joint::kElbowR, joint::kHandR}};
  for (const auto& side : sides) {
    const std::string x = side.x;
    s.joints.row(side.thigh) = head("upperleg01" + x);
    s.joints.row(side.knee) = head("lowerleg01" + x);
    s.joints.row(side.ankle) = head("foot" + x);
    s.joints.row(side.foot) = tail("foot" + x);
    s.joints.row(side.shoulder) = head("upperarm01" + x);
    s.joints.row(side.elbow) = head("lowerarm01" + x);
    s.joints.row(side.hand) = head("wrist" + x);
  }
  return s;
}

SkinWeights collapse_weights(const MakeHumanRig& rig) {
  const std::vector<int> map = collapse_bone_map(rig);
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(rig.weights.nonZeros()));
  for (Eigen::Index r = 0; r < rig.weights.outerSize(); ++r) {
    for (SkinWeights::InnerIterator it(rig.weights, r); it; ++it) {
      t.emplace_back(static_cast<int>(r), map[static_cast<size_t>(it.col())], it.value());
    }
  }
  SkinWeights W(rig.weights.rows(), kNumBones);
  W.setFromTriplets(t.begin(), t.end());  // sums the weights mapped to the same bone
  // Renormalise (the MakeHuman rows already sum to 1 up to rounding; this makes it exact).
  for (Eigen::Index r = 0; r < W.outerSize(); ++r) {
    double sum = 0;
    for (SkinWeights::InnerIterator it(W, r); it; ++it) sum += it.value();
    if (sum > 0) {
      for (SkinWeights::InnerIterator it(W, r); it; ++it) it.valueRef() /= sum;
    }
  }
  return W;
}

std::array<int, kNumBones> collapse_first_bones(const MakeHumanRig& rig) {
  std::array<int, kNumBones> first{};
  first[bone::kLowerBack] = required_bone(rig, "root");
  first[bone::kUpperBack] = required_bone(rig, "spine03");
  first[bone::kHead] = required_bone(rig, "neck01");
  for (const auto& [x, cl, ua, fa, hp, th, sh, ft] :
       {std::tuple{".L", bone::kClavicleL, bone::kUpperarmL, bone::kForearmL, bone::kHipL,
                   bone::kThighL, bone::kShinL, bone::kFootL},
        std::tuple{".R", bone::kClavicleR, bone::kUpperarmR, bone::kForearmR, bone::kHipR,
                   bone::kThighR, bone::kShinR, bone::kFootR}}) {
    const std::string s = x;
    first[cl] = required_bone(rig, "clavicle" + s);
    first[ua] = required_bone(rig, "upperarm01" + s);
    first[fa] = required_bone(rig, "lowerarm01" + s);
    first[hp] = required_bone(rig, "pelvis" + s);
    first[th] = required_bone(rig, "upperleg01" + s);
    first[sh] = required_bone(rig, "lowerleg01" + s);
    first[ft] = required_bone(rig, "foot" + s);
  }
  return first;
}

MakeHumanPose makehuman_pose_from_posture(const MakeHumanRig& rig, const Skeleton& skeleton,
                                          const Posture& posture) {
  const BoneTransforms B17 = bone_transforms(skeleton, posture);  // validates the posture
  MakeHumanPose pose = makehuman_identity_pose(rig);
  pose.global = B17[bone::kLowerBack];  // T(hips + t)·s·R_0·T(−hips)
  const std::array<int, kNumBones> first = collapse_first_bones(rig);
  for (int b = 1; b < kNumBones; ++b) {
    pose.rotation[static_cast<size_t>(first[b])] = axis_angle_to_matrix(posture.rotation[b]);
  }
  return pose;
}

}  // namespace bodyshape
