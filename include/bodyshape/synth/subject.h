// A generated person (DESIGN §8): a MakeHuman body shaped by macro and detail parameters, rigged
// with the MakeHuman default skeleton, posed in the standard posture (the rest pose), a CC0 BVH
// pose, or a random posture within joint limits; and dressed with fitted clothes.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bodyshape/skeleton/bvh.h"
#include "bodyshape/skeleton/makehuman_rig.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "bodyshape/skeleton/rigged_template.h"
#include "bodyshape/synth/clothes.h"
#include "bodyshape/synth/makehuman.h"

namespace bodyshape {

/// Everything loaded once from the assets to make subjects: the shape model, the rig, the
/// collapsed 17-bone weights and the library of CC0 poses (poses/*.bvh).
class BodyFactory {
 public:
  explicit BodyFactory(const std::filesystem::path& assets_dir);
  ~BodyFactory();
  BodyFactory(BodyFactory&&) noexcept;

  const std::filesystem::path& assets_dir() const;
  const MakeHumanModel& model() const;
  const MakeHumanRig& rig() const;
  /// #19158 × 17 collapsed weights (DESIGN §3).
  const SkinWeights& collapsed_weights() const;
  /// Names (file stems) and motions of the CC0 pose library, sorted by name; the T pose is left
  /// out (it is a calibration pose, not a posture people stand in).
  const std::vector<std::pair<std::string, BvhMotion>>& poses() const;
  /// A garment or proxy, read once and cached (e.g.
  /// "clothes/male_casualsuit01/male_casualsuit01.mhclo" or
  /// "proxymeshes/female1605/female1605.proxy"), relative to the assets folder.
  const ProxyFit& proxy(const std::string& relative_path) const;
  /// The relative path of the .mhclo of a clothes folder name ("male_casualsuit01"), or of
  /// the .proxy of a proxymeshes folder name; InvalidInput naming the known ones otherwise.
  std::string clothes_path(const std::string& name) const;
  std::string proxy_path(const std::string& name) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A shaped person in the rest (standard) posture.
struct Subject {
  ShapeParameters parameters;
  Vertices rest;           ///< all 19158 MakeHuman vertices, metres
  MakeHumanRest rig_rest;  ///< bone heads, tails and frames of this shape
  Skeleton skeleton;       ///< the 17-bone skeleton of this shape (DESIGN §3 joints)
};

Subject make_subject(const BodyFactory& factory, const ShapeParameters& parameters);

/// A posture of a subject on the full MakeHuman skeleton, with where it came from.
struct SubjectPose {
  MakeHumanPose pose;
  std::string source;  ///< "standard", "bvh:<name>" or "random"
};

SubjectPose standard_pose(const BodyFactory& factory);
SubjectPose library_pose(const BodyFactory& factory, const Subject& subject, int index);
/// A random posture within joint limits without a limb through the torso (DESIGN §8).
SubjectPose random_pose(const BodyFactory& factory, const Subject& subject, std::mt19937_64& rng,
                        const PostureSamplingOptions& options = {});

/// A posed subject: all 19158 vertices and the 18 joints of the 17-bone skeleton.
struct PosedSubject {
  Vertices V;
  Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor> joints;
  BoneTransforms transforms;                   ///< the MakeHuman bone transforms used
  Skinning skinning = Skinning::kLinearBlend;  ///< how V (and posed_proxy) were skinned
};
PosedSubject pose_subject(const BodyFactory& factory, const Subject& subject,
                          const MakeHumanPose& pose, Skinning skinning = Skinning::kLinearBlend);

/// The body (13380 vertices and the body faces) of a posed or rest vertex set.
Mesh body_of(const BodyFactory& factory, const Vertices& all_vertices);

/// A proxy or garment fitted to the subject and posed like it (weights interpolated from the
/// three reference body vertices, DESIGN §8).
Mesh posed_proxy(const BodyFactory& factory, const ProxyFit& fit, const Subject& subject,
                 const PosedSubject& posed);

/// The rigged template of a subject at a resolution: "full" (the hm08 body) or a proxy.
RiggedTemplate subject_template(const BodyFactory& factory, const Subject& subject,
                                const std::string& resolution = "full");

}  // namespace bodyshape
