// skeleton/animation.h — per-frame motion of a Skeleton, and the Take that exporters write.
#pragma once

#include <optional>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace vid2rig {

// Sampled animation, one key per frame for every joint (BVH-like: no sparse curves).
struct Animation {
  double fps = 30.0;  // frames per second; frame f is at time f / fps seconds
  int frame_count = 0;
  // Root joint origin in the world frame, metres, [frame].
  std::vector<glm::vec3> root_translations_m;
  // parent_from_joint rotation of every joint relative to its rest orientation (identity = rest),
  // [frame * joint_count + joint]. For the root it is world_from_root.
  std::vector<glm::quat> local_rotations;
  // Optional per-frame joint origins in the parent's frame, metres, [frame * joint_count + joint], for
  // rigs that animate translations on non-root joints (Bandai's 6 channels everywhere). Empty means
  // every non-root joint sits at its rest offset. The root's entry is ignored: root_translations_m rules.
  std::vector<glm::vec3> local_translations_m;

  glm::quat Rotation(int frame, int joint, int joint_count) const {
    return local_rotations[static_cast<size_t>(frame) * joint_count + joint];
  }
  // Checks sizes against the skeleton, fps > 0, and finite unit quaternions.
  Status Validate(const Skeleton& skeleton) const;
};

// What the vision pipeline saw: joint positions in the input video and how sure it is of each.
struct ImageTrack {
  int width_px = 0;
  int height_px = 0;
  // Joint position in the image, pixels (origin top-left, x right, y down), [frame * joint_count + joint].
  std::vector<glm::vec2> joints_in_image_px;
  std::vector<float> confidence;  // 0..1, [frame * joint_count + joint]
};

// A skeleton with its animation: what readers return and exporters write.
struct Take {
  Skeleton skeleton;
  Animation animation;
  std::optional<ImageTrack> image;  // present only for takes that came from video
  double subject_height_m = 0;      // standing height used for metric scale; 0 when unknown
  Status Validate() const;
};

}  // namespace vid2rig
