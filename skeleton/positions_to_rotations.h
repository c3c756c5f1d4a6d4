// skeleton/positions_to_rotations.h — per-frame 3D joint positions -> local joint rotations.
//
// The vision pipeline produces positions; BVH and glTF need rotations. This job turns one into the
// other for the 16-joint body model so that forward kinematics gives the positions back (exactly, up
// to float error, when the input's bone lengths and torso shape match the skeleton), with limb twist
// chosen so elbows and knees bend about a fixed hinge axis and never flip between frames.
#pragma once

#include <span>

#include <glm/vec3.hpp>

#include "skeleton/animation.h"

namespace vid2rig {

struct PositionsToRotationsOptions {
  // Below this elbow/knee bend (degrees) the limb is nearly straight and its hinge plane is poorly
  // defined, so the previous frame's hinge axis is kept (projected onto the new bone).
  double straight_limb_deg = 12.0;
  // A bend that comes out "backwards" against the previous hinge axis by less than this (degrees) is
  // read as slight hyperextension, not as a 180° twist of the whole limb.
  double max_hyperextension_deg = 20.0;

  bool Check() const {
    return straight_limb_deg >= 0 && straight_limb_deg < 90 && max_hyperextension_deg >= 0 &&
           max_hyperextension_deg < 90;
  }
};

struct PositionsToRotationsJob {
  // Inputs.
  const Skeleton* skeleton = nullptr;  // the body model (body::IsBodyModel) in its T-pose rest
  // Joint positions, world frame, metres, [frame * body::kJointCount + joint].
  std::span<const glm::vec3> joints_in_world_m;
  double fps = 30.0;
  PositionsToRotationsOptions options;
  // Output: root translation = abdomen position; local rotations relative to the T-pose rest.
  Animation* output = nullptr;

  Status Validate() const;
  Status Run() const;
};

}  // namespace vid2rig
