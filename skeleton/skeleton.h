// skeleton/skeleton.h — a general joint hierarchy, flat and index-based (ozz-style runtime skeleton).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "skeleton/status.h"

namespace vid2rig {

// A tree of joints stored in depth-first order, so parents[i] < i and a single pass from 0 upward
// visits every parent before its children. Rest rotations are identity by construction: the rest pose
// is fully described by the offsets (as in BVH), which is what makes a T-pose rest well defined.
struct Skeleton {
  std::vector<std::string> names;  // unique joint names, e.g. "LeftElbow"
  std::vector<int16_t> parents;    // parents[0] == -1 (the root); parents[i] < i otherwise
  // Joint origin in its parent's frame at rest, metres. For the root: its rest position in the world.
  std::vector<glm::vec3> rest_offsets_m;
  // Tip of a limb end (BVH "End Site") in the joint's own frame, metres; empty where there is none.
  std::vector<std::optional<glm::vec3>> end_sites_m;

  int JointCount() const { return static_cast<int>(names.size()); }
  // Index of the joint with this exact name, or -1.
  int Find(std::string_view name) const;
  std::vector<int> Children(int joint) const;
  // Checks sizes, the DFS parent order, unique names and finite offsets.
  Status Validate() const;
};

// Rest positions of every joint in the world frame, metres (rest rotations are identity).
std::vector<glm::vec3> RestJointPositions(const Skeleton& skeleton);

// Size of the rest pose's bounding box (joints and End Sites) along X, Y and Z, metres.
glm::vec3 RestExtentM(const Skeleton& skeleton);

}  // namespace vid2rig
