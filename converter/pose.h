// converter/pose.h — per-frame joint sets of the 16-joint body model, in the image and in the world.
#pragma once

#include <array>
#include <string_view>

#include <glm/vec3.hpp>
#include <opencv2/core/types.hpp>

#include "skeleton/body_model.h"

namespace vid2rig {

// Joints of one frame in image pixels (origin top-left, x right, y down), body-model order, with how
// sure we are of each (0 = lost/guessed, 1 = confident).
struct Pose2D {
  std::array<cv::Point2f, body::kJointCount> joint_in_image_px{};
  std::array<float, body::kJointCount> confidence{};
};

// Joints of one frame in the world frame of the output contract (metres, Y up, Z toward the camera).
using Pose3D = std::array<glm::vec3, body::kJointCount>;

// Which way the subject faces the camera. Joint names are always the subject's own left/right, so for a
// subject facing the camera (kFront) the left joints are on the image's right.
enum class Facing { kFront, kBack };

inline std::string_view FacingName(Facing facing) { return facing == Facing::kFront ? "front" : "back"; }

}  // namespace vid2rig
