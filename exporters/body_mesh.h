// exporters/body_mesh.h — a simple rigidly skinned body for any Skeleton, built in its rest pose.
//
// Used by the glTF writer (and so the FBX one): it gives a skeleton-only take something a viewer can show.
// One tapered octagonal prism per bone, from each joint to each child and, for leaves, to the End Site
// (or a short tip along the incoming bone). Every vertex of a bone moves rigidly with the joint the
// bone starts at.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "skeleton/skeleton.h"

namespace vid2rig {

struct BodyMesh {
  std::vector<glm::vec3> positions_m;  // [vertex], world frame, metres, the skeleton's rest (bind) pose
  std::vector<glm::vec3> normals;      // [vertex], unit, world frame (flat shading: faces own their vertices)
  std::vector<uint32_t> indices;       // triangles, counter-clockwise seen from outside
  std::vector<int> joints;             // [vertex], the joint that moves the vertex (weight 1)

  int VertexCount() const { return static_cast<int>(positions_m.size()); }
  bool Empty() const { return positions_m.empty(); }
};

// Vertices per bone: 8 quads for the sides, 8 vertices for each cap.
inline constexpr int kBodyMeshVerticesPerBone = 8 * 4 + 2 * 8;
inline constexpr int kBodyMeshTrianglesPerBone = 8 * 2 + 2 * 6;

// Bone thickness is a share of its length, clamped to 2..8 cm scaled by the rest height
// relative to a 1.75 m person. Bones shorter than 1e-6 m are skipped. `skeleton` must be valid.
BodyMesh BuildBodyMesh(const Skeleton& skeleton);

}  // namespace vid2rig
