#include "skeleton/animation.h"

#include <cmath>

#include <fmt/format.h>

namespace vid2rig {
namespace {

bool Finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

Status Animation::Validate(const Skeleton& skeleton) const {
  const size_t joints = skeleton.JointCount();
  // Key times f / fps are stored as float: outside this range they overflow or stop increasing.
  if (!(fps >= 0.01 && fps <= 100000)) {
    return MakeError(ErrorKind::kInput, fmt::format("frame rate {} fps is outside 0.01..100000", fps));
  }
  if (frame_count < 0) return MakeError(ErrorKind::kInput, "negative frame count");
  const size_t frames = frame_count;
  if (root_translations_m.size() != frames) {
    return MakeError(ErrorKind::kInternal, "root translations do not match the frame count");
  }
  if (local_rotations.size() != frames * joints) {
    return MakeError(ErrorKind::kInternal, "rotations do not match frames x joints");
  }
  if (!local_translations_m.empty() && local_translations_m.size() != frames * joints) {
    return MakeError(ErrorKind::kInternal, "local translations do not match frames x joints");
  }
  for (size_t f = 0; f < frames; ++f) {
    if (!Finite(root_translations_m[f])) {
      return MakeError(ErrorKind::kInput, fmt::format("frame {}: non-finite root translation", f));
    }
    for (size_t j = 0; j < joints; ++j) {
      const glm::quat& q = local_rotations[f * joints + j];
      const float norm = glm::length(q);
      if (!std::isfinite(norm) || std::abs(norm - 1.0f) > 1e-3f) {
        return MakeError(ErrorKind::kInput,
                         fmt::format("frame {}: joint '{}' rotation is not a unit quaternion", f, skeleton.names[j]));
      }
      if (!local_translations_m.empty() && !Finite(local_translations_m[f * joints + j])) {
        return MakeError(ErrorKind::kInput,
                         fmt::format("frame {}: joint '{}' has a non-finite translation", f, skeleton.names[j]));
      }
    }
  }
  return {};
}

Status Take::Validate() const {
  if (auto s = skeleton.Validate(); !s) return s;
  if (auto s = animation.Validate(skeleton); !s) return s;
  if (image) {
    const size_t n = static_cast<size_t>(animation.frame_count) * skeleton.JointCount();
    if (image->joints_in_image_px.size() != n || image->confidence.size() != n) {
      return MakeError(ErrorKind::kInternal, "image track does not match frames x joints");
    }
  }
  return {};
}

}  // namespace vid2rig
