// skeleton/retarget.h — mocap of a common rig family onto the 16-joint body model, by joint names.
#pragma once

#include <string_view>

#include "skeleton/animation.h"

namespace vid2rig {

// A rig family we know the joint names of (CMU cgspeed/MotionBuilder and Mixamo, CMU 3ds Max,
// Bandai Namco, iClone CC, our own body model).
struct RigProfile {
  std::string_view name;
  // Source joint names for chest, neck, head, then shoulder/elbow/wrist left and right, then hip/knee/
  // ankle left and right ("A|B": the first that exists). The abdomen is derived (see Retarget...).
  std::string_view joints[15];
};

// The profile whose names all exist in the skeleton (ignoring "prefix:" namespaces), or nullptr.
const RigProfile* DetectRigProfile(const Skeleton& skeleton);

// Joint positions of the source mapped onto the body model, world frame, metres,
// [frame * body::kJointCount + joint]. The head joint is the head's centre: halfway from the source's
// head joint to its End Site when it has one. The abdomen sits on the line from the hip centre to the
// chest at the anthropometric navel height ((0.600 - 0.530) / (0.720 - 0.530) of the way).
Expected<std::vector<glm::vec3>> BodyModelPositions(const Take& source);

// The source take as a body-model take: fitted T-pose skeleton, rotations from the solver.
Expected<Take> RetargetToBodyModel(const Take& source);

}  // namespace vid2rig
