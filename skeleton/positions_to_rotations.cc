#include "skeleton/positions_to_rotations.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/gtx/quaternion.hpp>

#include "skeleton/body_model.h"
#include "skeleton/frames.h"

namespace vid2rig {
namespace {

using namespace body;

// Any unit vector perpendicular to `v`.
glm::vec3 AnyPerpendicular(glm::vec3 v) {
  const glm::vec3 axis = std::abs(v.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  return glm::normalize(glm::cross(v, axis));
}

// world_from_joint that takes the rest axes (rest_primary, rest_secondary) onto the posed ones.
glm::quat AlignAxes(glm::vec3 rest_primary, glm::vec3 rest_secondary, glm::vec3 posed_primary,
                    glm::vec3 posed_secondary, glm::quat fallback) {
  glm::mat3 rest, posed;
  if (!FrameFromAxes(rest_primary, rest_secondary, &rest)) return fallback;
  if (!FrameFromAxes(posed_primary, posed_secondary, &posed)) {
    // Degenerate pose: keep the primary axis exact and take the secondary from the fallback.
    if (!FrameFromAxes(posed_primary, fallback * rest_secondary, &posed) &&
        !FrameFromAxes(posed_primary, AnyPerpendicular(posed_primary), &posed)) {
      return fallback;
    }
  }
  return glm::normalize(glm::quat_cast(posed * glm::transpose(rest)));
}

// A spine vector, or zero where it has no direction of its own (HasSpineDirection): the same joints read
// from BVH (exactly on one point) and from FBX (1e-6 m apart) must solve alike.
glm::vec3 Spine(glm::vec3 up, glm::vec3 across) { return HasSpineDirection(up, across) ? up : glm::vec3(0); }

// The shortest-arc rotation taking direction `from` onto `to` (both non-zero).
glm::quat Swing(glm::vec3 from, glm::vec3 to) {
  if (!(glm::length(from) > 1e-9f) || !(glm::length(to) > 1e-9f)) return glm::identity<glm::quat>();
  from = glm::normalize(from);
  to = glm::normalize(to);
  const float c = glm::dot(from, to);
  if (c < -0.999999f) return glm::angleAxis(glm::pi<float>(), AnyPerpendicular(from));
  return glm::normalize(glm::rotation(from, to));
}

// A two-bone limb: upper joint (shoulder/hip) -> middle (elbow/knee) -> end (wrist/ankle).
struct Limb {
  Joint upper, middle, end;
  glm::vec3 rest_flexion_dir;  // where the end bone goes when the middle joint flexes, at rest
};
constexpr Limb kLimbs[] = {
    {kLeftShoulder, kLeftElbow, kLeftWrist, {0, 0, 1}},   // elbows flex forward (+Z)
    {kRightShoulder, kRightElbow, kRightWrist, {0, 0, 1}},
    {kLeftHip, kLeftKnee, kLeftAnkle, {0, 0, -1}},        // knees flex backward (-Z)
    {kRightHip, kRightKnee, kRightAnkle, {0, 0, -1}},
};

}  // namespace

Status PositionsToRotationsJob::Validate() const {
  if (!skeleton || !output) return MakeError(ErrorKind::kInternal, "positions-to-rotations: missing input or output");
  if (!body::IsBodyModel(*skeleton)) return MakeError(ErrorKind::kInternal, "positions-to-rotations needs the body model");
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "positions-to-rotations: bad options");
  if (joints_in_world_m.size() % kJointCount != 0) {
    return MakeError(ErrorKind::kInternal, "positions-to-rotations: positions are not frames x 16");
  }
  if (!(fps > 0)) return MakeError(ErrorKind::kUsage, "positions-to-rotations: fps must be positive");
  for (const glm::vec3& p : joints_in_world_m) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      return MakeError(ErrorKind::kInput, "positions-to-rotations: non-finite joint position");
    }
  }
  return {};
}

Status PositionsToRotationsJob::Run() const {
  if (auto status = Validate(); !status) return status;
  const int frames = static_cast<int>(joints_in_world_m.size() / kJointCount);
  const std::vector<glm::vec3> rest = RestJointPositions(*skeleton);
  const auto rest_bone = [&](int child) { return skeleton->rest_offsets_m[child]; };
  const float straight = glm::radians(static_cast<float>(options.straight_limb_deg));
  const float hyperextension = glm::radians(static_cast<float>(options.max_hyperextension_deg));

  Animation& out = *output;
  out.fps = fps;
  out.frame_count = frames;
  out.root_translations_m.assign(frames, glm::vec3(0));
  out.local_rotations.assign(static_cast<size_t>(frames) * kJointCount, glm::identity<glm::quat>());
  out.local_translations_m.clear();

  glm::vec3 previous_hinge[4];  // hinge axis of each limb in the previous frame, world frame
  bool have_previous_hinge[4] = {false, false, false, false};
  std::array<glm::quat, kJointCount> world_from_joint;
  world_from_joint.fill(glm::identity<glm::quat>());

  for (int f = 0; f < frames; ++f) {
    const glm::vec3* p = &joints_in_world_m[static_cast<size_t>(f) * kJointCount];
    const glm::quat previous_abdomen = world_from_joint[kAbdomen];
    const glm::quat previous_chest = world_from_joint[kChest];
    // Torso: spine direction plus the line through the hips (abdomen) or shoulders (chest).
    world_from_joint[kAbdomen] =
        AlignAxes(rest[kChest] - rest[kAbdomen], rest[kLeftHip] - rest[kRightHip],
                  Spine(p[kChest] - p[kAbdomen], p[kLeftHip] - p[kRightHip]), p[kLeftHip] - p[kRightHip], previous_abdomen);
    world_from_joint[kChest] =
        AlignAxes(rest[kNeck] - rest[kChest], rest[kLeftShoulder] - rest[kRightShoulder],
                  Spine(p[kNeck] - p[kChest], p[kLeftShoulder] - p[kRightShoulder]), p[kLeftShoulder] - p[kRightShoulder],
                  previous_chest);
    // Neck: the least rotation from the chest that points the head where it is; no twist is observable.
    {
      const glm::vec3 head_in_chest = glm::inverse(world_from_joint[kChest]) * (p[kHead] - p[kNeck]);
      world_from_joint[kNeck] = world_from_joint[kChest] * Swing(rest_bone(kHead), head_in_chest);
      world_from_joint[kHead] = world_from_joint[kNeck];
    }
    // Limbs: the upper bone's twist puts the hinge axis normal to the plane of the two bones.
    for (int l = 0; l < 4; ++l) {
      const Limb& limb = kLimbs[l];
      const glm::quat& world_from_parent = world_from_joint[kParents[limb.upper]];
      const glm::vec3 rest_upper = glm::normalize(rest_bone(limb.middle));
      const glm::vec3 rest_hinge = glm::normalize(glm::cross(rest_upper, limb.rest_flexion_dir));
      glm::vec3 upper = p[limb.middle] - p[limb.upper];
      glm::vec3 lower = p[limb.end] - p[limb.middle];
      if (glm::length(upper) < 1e-9f) upper = world_from_parent * rest_upper;
      if (glm::length(lower) < 1e-9f) lower = upper;
      upper = glm::normalize(upper);
      lower = glm::normalize(lower);

      glm::vec3 reference = have_previous_hinge[l] ? previous_hinge[l] : world_from_parent * rest_hinge;
      reference -= glm::dot(reference, upper) * upper;
      reference = glm::length(reference) > 1e-6f ? glm::normalize(reference) : AnyPerpendicular(upper);

      const glm::vec3 cross = glm::cross(upper, lower);
      const float bend = std::atan2(glm::length(cross), glm::dot(upper, lower));
      glm::vec3 hinge = reference;
      if (bend >= straight) {
        hinge = glm::normalize(cross);
        // Against the previous axis and small: hyperextension of the same hinge, not a twist flip.
        if (glm::dot(hinge, reference) < 0 && bend < hyperextension) hinge = -hinge;
      }
      previous_hinge[l] = hinge;
      have_previous_hinge[l] = true;

      world_from_joint[limb.upper] = AlignAxes(rest_upper, rest_hinge, upper, hinge, world_from_parent);
      world_from_joint[limb.middle] =
          AlignAxes(rest_bone(limb.end), rest_hinge, lower, hinge, world_from_joint[limb.upper]);
      world_from_joint[limb.end] = world_from_joint[limb.middle];
    }

    out.root_translations_m[f] = p[kAbdomen];
    glm::quat* local = &out.local_rotations[static_cast<size_t>(f) * kJointCount];
    for (int j = 0; j < kJointCount; ++j) {
      const int parent = kParents[j];
      glm::quat q = parent < 0 ? world_from_joint[j] : glm::inverse(world_from_joint[parent]) * world_from_joint[j];
      q = glm::normalize(q);
      // q and -q are the same rotation; keep the hemisphere of the previous frame so interpolation
      // between keys never takes the long way round.
      if (f > 0 && glm::dot(q, local[j - static_cast<ptrdiff_t>(kJointCount)]) < 0) q = -q;
      local[j] = q;
    }
  }
  return {};
}

}  // namespace vid2rig
