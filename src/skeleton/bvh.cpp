#include "bodyshape/skeleton/bvh.h"

#include <charconv>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <ostream>
#include <sstream>
#include <unordered_set>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"

namespace bodyshape {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const char* channel_name(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition:
      return "Xposition";
    case BvhChannel::kYposition:
      return "Yposition";
    case BvhChannel::kZposition:
      return "Zposition";
    case BvhChannel::kXrotation:
      return "Xrotation";
    case BvhChannel::kYrotation:
      return "Yrotation";
    case BvhChannel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

bool is_rotation(BvhChannel c) {
  return c == BvhChannel::kXrotation || c == BvhChannel::kYrotation || c == BvhChannel::kZrotation;
}

int axis_of(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition:
    case BvhChannel::kXrotation:
      return 0;
    case BvhChannel::kYposition:
    case BvhChannel::kYrotation:
      return 1;
    default:
      return 2;
  }
}

struct Token {
  std::string text;
  long line;
};

// A cursor over the whitespace-separated tokens of the HIERARCHY part, with line numbers.
class Tokens {
 public:
  Tokens(std::vector<Token> tokens, std::string path)
      : t_(std::move(tokens)), path_(std::move(path)) {}
  bool done() const { return i_ >= t_.size(); }
  const Token& peek() const {
    if (done()) throw IOError(path_, "unexpected end of file in HIERARCHY");
    return t_[i_];
  }
  const Token& next() {
    const Token& t = peek();
    ++i_;
    return t;
  }
  void expect(const std::string& word) {
    const Token& t = next();
    if (t.text != word)
      throw IOError(path_, t.line, "expected \"" + word + "\", found \"" + t.text + "\"");
  }
  double number() {
    const Token& t = next();
    double v = 0;
    const char* b = t.text.data();
    const char* e = b + t.text.size();
    auto [p, ec] = std::from_chars(b, e, v);
    if (ec != std::errc() || p != e)
      throw IOError(path_, t.line, "expected a number, found \"" + t.text + "\"");
    if (!std::isfinite(v)) throw IOError(path_, t.line, "non-finite number \"" + t.text + "\"");
    return v;
  }
  size_t position() const { return i_; }
  const std::string& path() const { return path_; }

 private:
  std::vector<Token> t_;
  size_t i_ = 0;
  std::string path_;
};

void read_joint(Tokens& tk, BvhMotion& m, int parent, std::unordered_set<std::string>& names,
                int& channel_count, int depth) {
  if (depth > 1000) throw IOError(tk.path(), tk.peek().line, "hierarchy nested too deeply");
  const Token& name = tk.next();
  if (!names.insert(name.text).second)
    throw IOError(tk.path(), name.line, "duplicate joint name \"" + name.text + "\"");
  BvhJoint j;
  j.name = name.text;
  j.parent = parent;
  tk.expect("{");
  tk.expect("OFFSET");
  for (int a = 0; a < 3; ++a) j.offset(a) = tk.number();
  const long ch_line = tk.peek().line;
  tk.expect("CHANNELS");
  const double n = tk.number();
  if (n < 0 || n > 6 || n != std::floor(n))
    throw IOError(tk.path(), ch_line, "channel count must be 0..6");
  int seen_rot = 0, seen_pos = 0;
  for (int c = 0; c < static_cast<int>(n); ++c) {
    const Token& t = tk.next();
    static const std::pair<const char*, BvhChannel> kNames[] = {
        {"Xposition", BvhChannel::kXposition}, {"Yposition", BvhChannel::kYposition},
        {"Zposition", BvhChannel::kZposition}, {"Xrotation", BvhChannel::kXrotation},
        {"Yrotation", BvhChannel::kYrotation}, {"Zrotation", BvhChannel::kZrotation}};
    bool ok = false;
    for (const auto& [s, ch] : kNames) {
      if (t.text == s) {
        const int bit = 1 << axis_of(ch);
        int& seen = is_rotation(ch) ? seen_rot : seen_pos;
        if (seen & bit) throw IOError(tk.path(), t.line, "channel " + t.text + " given twice");
        seen |= bit;
        j.channels.push_back(ch);
        ok = true;
      }
    }
    if (!ok) {
      throw IOError(tk.path(), t.line,
                    "unknown channel \"" + t.text + "\" (joint " + j.name + " declares " +
                        std::to_string(static_cast<int>(n)) + " channels)");
    }
  }
  j.first_channel = channel_count;
  channel_count += static_cast<int>(j.channels.size());
  const int self = static_cast<int>(m.joints.size());
  m.joints.push_back(j);
  while (true) {
    const Token& t = tk.next();
    if (t.text == "JOINT") {
      read_joint(tk, m, self, names, channel_count, depth + 1);
    } else if (t.text == "End") {
      tk.expect("Site");
      tk.expect("{");
      tk.expect("OFFSET");
      Eigen::Vector3d e;
      for (int a = 0; a < 3; ++a) e(a) = tk.number();
      tk.expect("}");
      if (m.joints[self].end_site)
        throw IOError(tk.path(), t.line, "joint " + j.name + " has two End Sites");
      m.joints[self].end_site = e;
    } else if (t.text == "}") {
      return;
    } else {
      throw IOError(tk.path(), t.line, "expected JOINT, End Site or }, found \"" + t.text + "\"");
    }
  }
}

}  // namespace

int BvhMotion::num_channels() const {
  int n = 0;
  for (const BvhJoint& j : joints) n += static_cast<int>(j.channels.size());
  return n;
}

int BvhMotion::find_joint(const std::string& name) const {
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == name) return static_cast<int>(j);
  }
  return -1;
}

PointRows BvhMotion::rest_positions() const {
  PointRows P(static_cast<Eigen::Index>(joints.size()), 3);
  for (size_t j = 0; j < joints.size(); ++j) {
    const Eigen::RowVector3d o = joints[j].offset.transpose();
    P.row(static_cast<Eigen::Index>(j)) =
        joints[j].parent < 0 ? o : Eigen::RowVector3d(P.row(joints[j].parent) + o);
  }
  return P;
}

BvhMotion read_bvh(const std::filesystem::path& path) {
  const std::string text = read_text_file(path);
  const std::string file = path.string();
  if (text.empty()) throw IOError(file, "empty file");
  // Split into lines once; the hierarchy is token-based, the motion line-based.
  std::vector<std::string_view> lines;
  for (size_t a = 0; a <= text.size();) {
    size_t b = text.find('\n', a);
    if (b == std::string::npos) b = text.size();
    std::string_view l(text.data() + a, b - a);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    lines.push_back(l);
    a = b + 1;
  }
  auto words = [](std::string_view l) {
    std::vector<std::string> w;
    size_t i = 0;
    while (i < l.size()) {
      while (i < l.size() && std::isspace(static_cast<unsigned char>(l[i]))) ++i;
      size_t j = i;
      while (j < l.size() && !std::isspace(static_cast<unsigned char>(l[j]))) ++j;
      if (j > i) w.emplace_back(l.substr(i, j - i));
      i = j;
    }
    return w;
  };
  size_t motion_line = lines.size();
  std::vector<Token> tokens;
  for (size_t i = 0; i < lines.size(); ++i) {
    auto w = words(lines[i]);
    if (!w.empty() && w[0] == "MOTION") {
      motion_line = i;
      break;
    }
    for (auto& s : w) tokens.push_back({std::move(s), static_cast<long>(i + 1)});
  }
  Tokens tk(std::move(tokens), file);
  BvhMotion m;
  if (tk.done()) throw IOError(file, 1, "expected HIERARCHY");
  tk.expect("HIERARCHY");
  tk.expect("ROOT");
  std::unordered_set<std::string> names;
  int channels = 0;
  read_joint(tk, m, -1, names, channels, 0);
  if (!tk.done())
    throw IOError(file, tk.peek().line,
                  "unexpected \"" + tk.peek().text + "\" after the root joint (one ROOT only)");
  if (motion_line >= lines.size()) throw IOError(file, "missing MOTION section");

  // MOTION / Frames: N / Frame Time: t / N lines of `channels` numbers.
  size_t li = motion_line + 1;
  auto next_nonempty = [&]() -> std::vector<std::string> {
    while (li < lines.size()) {
      auto w = words(lines[li++]);
      if (!w.empty()) return w;
    }
    return {};
  };
  auto to_number = [&](const std::string& s, long line) {
    double v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || p != s.data() + s.size() || !std::isfinite(v)) {
      throw IOError(file, line, "expected a finite number, found \"" + s + "\"");
    }
    return v;
  };
  auto w = next_nonempty();
  if (w.size() != 2 || w[0] != "Frames:")
    throw IOError(file, static_cast<long>(li), "expected \"Frames: <count>\"");
  const double nf = to_number(w[1], static_cast<long>(li));
  if (nf < 0 || nf != std::floor(nf) || nf > 1e7)
    throw IOError(file, static_cast<long>(li), "bad frame count " + w[1]);
  w = next_nonempty();
  if (w.size() != 3 || w[0] != "Frame" || w[1] != "Time:")
    throw IOError(file, static_cast<long>(li), "expected \"Frame Time: <seconds>\"");
  m.frame_time = to_number(w[2], static_cast<long>(li));
  if (!(m.frame_time > 0)) throw IOError(file, static_cast<long>(li), "frame time must be > 0");
  const int num_frames = static_cast<int>(nf);
  m.frames.resize(num_frames, channels);
  for (int f = 0; f < num_frames; ++f) {
    w = next_nonempty();
    const long line = static_cast<long>(li);
    if (w.empty())
      throw IOError(file, "truncated: " + std::to_string(f) + " of " + std::to_string(num_frames) +
                              " frames");
    if (static_cast<int>(w.size()) != channels) {
      throw IOError(file, line,
                    "frame " + std::to_string(f) + " has " + std::to_string(w.size()) +
                        " values, the hierarchy declares " + std::to_string(channels) +
                        " channels");
    }
    for (int c = 0; c < channels; ++c) m.frames(f, c) = to_number(w[static_cast<size_t>(c)], line);
  }
  if (!next_nonempty().empty())
    throw IOError(file, static_cast<long>(li), "more frame lines than \"Frames:\" declares");
  return m;
}

void write_bvh(const std::filesystem::path& path, const BvhMotion& m) {
  if (m.frames.cols() != m.num_channels()) {
    throw InvalidInput("write_bvh: " + std::to_string(m.frames.cols()) + " frame columns for " +
                       std::to_string(m.num_channels()) + " channels");
  }
  write_file_atomic(path, [&](std::ostream& out) {
    out << "HIERARCHY\n";
    std::vector<std::vector<int>> children(m.joints.size());
    for (size_t j = 1; j < m.joints.size(); ++j)
      children[static_cast<size_t>(m.joints[j].parent)].push_back(static_cast<int>(j));
    std::ostringstream num;
    auto vec = [](const Eigen::Vector3d& v) {
      std::ostringstream s;
      s << std::fixed << std::setprecision(6) << v.x() << ' ' << v.y() << ' ' << v.z();
      return s.str();
    };
    // Recursive writer of one joint.
    auto write_joint = [&](auto&& self, int j, int depth) -> void {
      const BvhJoint& J = m.joints[static_cast<size_t>(j)];
      const std::string ind(static_cast<size_t>(depth), '\t');
      out << ind << (J.parent < 0 ? "ROOT " : "JOINT ") << J.name << '\n' << ind << "{\n";
      out << ind << "\tOFFSET " << vec(J.offset) << '\n';
      out << ind << "\tCHANNELS " << J.channels.size();
      for (BvhChannel c : J.channels) out << ' ' << channel_name(c);
      out << '\n';
      for (int c : children[static_cast<size_t>(j)]) self(self, c, depth + 1);
      if (J.end_site) {
        out << ind << "\tEnd Site\n"
            << ind << "\t{\n"
            << ind << "\t\tOFFSET " << vec(*J.end_site) << '\n'
            << ind << "\t}\n";
      }
      out << ind << "}\n";
    };
    if (!m.joints.empty()) write_joint(write_joint, 0, 0);
    out << "MOTION\nFrames: " << m.num_frames() << "\nFrame Time: " << std::setprecision(9)
        << m.frame_time << '\n';
    out << std::setprecision(9);
    for (int f = 0; f < m.num_frames(); ++f) {
      for (Eigen::Index c = 0; c < m.frames.cols(); ++c) out << (c ? " " : "") << m.frames(f, c);
      out << '\n';
    }
  });
}

Eigen::Matrix3d bvh_rotation(const BvhMotion& m, int frame, int joint) {
  const BvhJoint& J = m.joints.at(static_cast<size_t>(joint));
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  for (size_t c = 0; c < J.channels.size(); ++c) {
    if (!is_rotation(J.channels[c])) continue;
    const double a = m.frames(frame, J.first_channel + static_cast<int>(c)) * kDeg;
    R = R * Eigen::AngleAxisd(a, Eigen::Vector3d::Unit(axis_of(J.channels[c]))).toRotationMatrix();
  }
  return R;
}

Eigen::Vector3d bvh_position(const BvhMotion& m, int frame, int joint) {
  const BvhJoint& J = m.joints.at(static_cast<size_t>(joint));
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (size_t c = 0; c < J.channels.size(); ++c) {
    if (!is_rotation(J.channels[c]))
      p(axis_of(J.channels[c])) = m.frames(frame, J.first_channel + static_cast<int>(c));
  }
  return p;
}

Eigen::Vector3d rotation_to_bvh_euler(const Eigen::Matrix3d& R,
                                      const std::vector<BvhChannel>& order) {
  std::vector<int> axes;
  for (BvhChannel c : order) {
    if (is_rotation(c)) axes.push_back(axis_of(c));
  }
  if (axes.size() != 3 || axes[0] == axes[1] || axes[1] == axes[2] || axes[0] == axes[2]) {
    throw InvalidInput("rotation_to_bvh_euler: need three distinct rotation channels");
  }
  // Eigen: R = AngleAxis(e0, a0) · AngleAxis(e1, a1) · AngleAxis(e2, a2).
  return R.eulerAngles(axes[0], axes[1], axes[2]) / kDeg;
}

// ---- MakeHuman pose files. ----

MakeHumanPose makehuman_pose_from_bvh(const BvhMotion& motion, const MakeHumanRig& rig,
                                      const MakeHumanRest& rest, const BvhPoseOptions& options) {
  if (options.frame < 0 || options.frame >= motion.num_frames()) {
    throw InvalidInput("makehuman_pose_from_bvh: frame " + std::to_string(options.frame) +
                       " out of range (" + std::to_string(motion.num_frames()) + " frames)");
  }
  const PointRows file_rest = motion.rest_positions();
  bool z_up = options.up_axis == BvhUpAxis::kZ;
  if (options.up_axis == BvhUpAxis::kAuto) {
    const Eigen::RowVector3d extent =
        file_rest.colwise().maxCoeff() - file_rest.colwise().minCoeff();
    z_up = extent.z() > extent.y();
  }
  // C maps file coordinates to ours: identity for Y-up, (x, y, z) → (x, z, −y) for Z-up.
  Eigen::Matrix3d C = Eigen::Matrix3d::Identity();
  if (z_up) C << 1, 0, 0, 0, 0, 1, 0, -1, 0;

  const int nj = static_cast<int>(motion.joints.size());
  // Global rotations and rest positions of the BVH joints, in our axes.
  std::vector<Eigen::Matrix3d> G(static_cast<size_t>(nj));
  PointRows P(nj, 3);
  for (int j = 0; j < nj; ++j) {
    const int p = motion.joints[j].parent;
    const Eigen::Matrix3d R = C * bvh_rotation(motion, options.frame, j) * C.transpose();
    G[j] = p < 0 ? R : Eigen::Matrix3d(G[p] * R);
    P.row(j) = (C * file_rest.row(j).transpose()).transpose();
  }
  std::vector<std::vector<int>> bvh_children(static_cast<size_t>(nj));
  for (int j = 1; j < nj; ++j) bvh_children[motion.joints[j].parent].push_back(j);

  const int nb = rig.num_bones();
  std::vector<int> joint_of(static_cast<size_t>(nb), -1);
  int matched = 0;
  for (int b = 0; b < nb; ++b) {
    joint_of[b] = motion.find_joint(rig.bone_names[b]);
    matched += joint_of[b] >= 0;
  }
  if (matched == 0)
    throw InvalidInput("makehuman_pose_from_bvh: no BVH joint has the name of a rig bone");

  MakeHumanPose pose = makehuman_identity_pose(rig);
  std::vector<Eigen::Matrix3d> global(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    const int j = joint_of[b];
    const int p = rig.parent[b];
    const Eigen::Matrix3d parent_global = p < 0 ? Eigen::Matrix3d::Identity() : global[p];
    if (j < 0) {
      global[b] = parent_global;  // no data: rigid with its parent
    } else {
      Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
      if (options.retarget_rest_directions) {
        // The BVH's rest direction of this bone: towards the child joint that sits at the
        // bone's tail (a rig child whose head is at this bone's tail), or the End Site.
        const Eigen::Vector3d head = rest.head.row(b).transpose();
        const Eigen::Vector3d tail = rest.tail.row(b).transpose();
        const double length = (tail - head).norm();
        std::optional<Eigen::Vector3d> file_dir;
        double best = 0.01 * length;  // the child's head must be at the tail (1 % of the length)
        for (int c : bvh_children[j]) {
          const int cb = rig.find_bone(motion.joints[c].name);
          if (cb < 0 || rig.parent[cb] != b) continue;
          const double d = (rest.head.row(cb).transpose() - tail).norm();
          if (d <= best) {
            best = d;
            file_dir = (P.row(c) - P.row(j)).transpose();
          }
        }
        if (!file_dir && bvh_children[j].empty() && motion.joints[j].end_site) {
          file_dir = C * *motion.joints[j].end_site;
        }
        if (file_dir && file_dir->norm() > 0 && length > 0) {
          A = Eigen::Quaterniond::FromTwoVectors(tail - head, *file_dir).toRotationMatrix();
        }
      }
      global[b] = G[j] * A;
    }
    pose.rotation[b] = parent_global.transpose() * global[b];
  }

  if (options.apply_root_translation) {
    const int root_joint = 0;
    Eigen::Vector3d t = C * bvh_position(motion, options.frame, root_joint);
    // MakeHuman's pose library scales the root translation by the ratio of the body's
    // upperleg02.L length to the file's (so the feet stay on the ground for any body size).
    const int leg = rig.find_bone("upperleg02.L");
    const int leg_joint = motion.find_joint("upperleg02.L");
    if (leg >= 0 && leg_joint >= 0 && !bvh_children[leg_joint].empty()) {
      const double file_len = (P.row(bvh_children[leg_joint][0]) - P.row(leg_joint)).norm();
      const double body_len = (rest.tail.row(leg) - rest.head.row(leg)).norm();
      if (file_len > 0) t *= body_len / file_len;
    }
    pose.global = Eigen::Translation3d(t);
  }
  return pose;
}

// ---- 17-bone motions. ----

namespace {

const std::vector<BvhChannel> kRootChannels = {BvhChannel::kXposition, BvhChannel::kYposition,
                                               BvhChannel::kZposition, BvhChannel::kZrotation,
                                               BvhChannel::kXrotation, BvhChannel::kYrotation};
const std::vector<BvhChannel> kBoneChannels = {BvhChannel::kZrotation, BvhChannel::kXrotation,
                                               BvhChannel::kYrotation};

bool is_leaf(int b) {
  for (int c = 0; c < kNumBones; ++c) {
    if (kBoneParent[c] == b) return false;
  }
  return true;
}

}  // namespace

BvhMotion posture_motion_to_bvh(const Skeleton& skeleton, const std::vector<Posture>& postures,
                                double frame_time) {
  if (!(frame_time > 0)) throw InvalidInput("posture_motion_to_bvh: frame time must be > 0");
  double scale = 1.0;
  if (!postures.empty()) {
    scale = 0;
    for (const Posture& p : postures) scale += p.scale;
    scale /= static_cast<double>(postures.size());
  }
  const Eigen::Vector3d hips = skeleton.joints.row(joint::kHips).transpose();
  auto J = [&](int j) -> Eigen::Vector3d {
    return hips + scale * (skeleton.joints.row(j).transpose() - hips);
  };
  BvhMotion m;
  m.frame_time = frame_time;
  int channel = 0;
  for (int b = 0; b < kNumBones; ++b) {
    BvhJoint j;
    j.name = std::string(kBoneNames[b]);
    j.parent = kBoneParent[b];
    j.offset =
        b == 0 ? J(kBoneFrom[0]) : Eigen::Vector3d(J(kBoneFrom[b]) - J(kBoneFrom[kBoneParent[b]]));
    j.channels = b == 0 ? kRootChannels : kBoneChannels;
    if (is_leaf(b)) j.end_site = J(kBoneTo[b]) - J(kBoneFrom[b]);
    j.first_channel = channel;
    channel += static_cast<int>(j.channels.size());
    m.joints.push_back(std::move(j));
  }
  m.frames.resize(static_cast<Eigen::Index>(postures.size()), channel);
  for (size_t f = 0; f < postures.size(); ++f) {
    const Posture& p = postures[f];
    bone_transforms(skeleton, p);  // validates
    const auto fi = static_cast<Eigen::Index>(f);
    m.frames.block<1, 3>(fi, 0) = (hips + p.translation).transpose();
    m.frames.block<1, 3>(fi, 3) =
        rotation_to_bvh_euler(axis_angle_to_matrix(p.root_rotation), kBoneChannels).transpose();
    for (int b = 1; b < kNumBones; ++b) {
      m.frames.block<1, 3>(fi, m.joints[b].first_channel) =
          rotation_to_bvh_euler(axis_angle_to_matrix(p.rotation[b]), kBoneChannels).transpose();
    }
  }
  return m;
}

void write_posture_bvh(const std::filesystem::path& path, const Skeleton& skeleton,
                       const std::vector<Posture>& postures, double frame_time) {
  write_bvh(path, posture_motion_to_bvh(skeleton, postures, frame_time));
}

std::vector<Posture> postures_from_bvh(const BvhMotion& m, Skeleton* skeleton,
                                       const std::string& path) {
  if (m.joints.size() != static_cast<size_t>(kNumBones)) {
    throw IOError(path, "expected the 17 bones of the skeleton, found " +
                            std::to_string(m.joints.size()) + " joints");
  }
  for (int b = 0; b < kNumBones; ++b) {
    const BvhJoint& j = m.joints[b];
    if (j.name != kBoneNames[b] || j.parent != kBoneParent[b]) {
      throw IOError(path, "joint " + std::to_string(b) + " is \"" + j.name + "\", expected \"" +
                              std::string(kBoneNames[b]) + "\" with its parent");
    }
    std::vector<BvhChannel> rot;
    for (BvhChannel c : j.channels) {
      if (is_rotation(c)) rot.push_back(c);
    }
    if (rot.size() != 3) throw IOError(path, "joint \"" + j.name + "\" needs 3 rotation channels");
    if (is_leaf(b) && !j.end_site)
      throw IOError(path, "leaf joint \"" + j.name + "\" has no End Site");
  }
  const PointRows P = m.rest_positions();
  Skeleton s;
  for (int b = 0; b < kNumBones; ++b) {
    s.joints.row(kBoneFrom[b]) = P.row(b);
    if (is_leaf(b)) s.joints.row(kBoneTo[b]) = P.row(b) + m.joints[b].end_site->transpose();
  }
  if (skeleton) *skeleton = s;
  std::vector<Posture> out(static_cast<size_t>(m.num_frames()));
  for (int f = 0; f < m.num_frames(); ++f) {
    Posture& p = out[static_cast<size_t>(f)];
    p.root_rotation = matrix_to_axis_angle(bvh_rotation(m, f, 0));
    p.translation = bvh_position(m, f, 0) - s.joints.row(joint::kHips).transpose();
    for (int b = 1; b < kNumBones; ++b) p.rotation[b] = matrix_to_axis_angle(bvh_rotation(m, f, b));
  }
  return out;
}

}  // namespace bodyshape
