#include "exporters/body_mesh.h"

#include <algorithm>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "skeleton/body_model.h"

namespace vid2rig {
namespace {

// Distance from p to the segment a-b.
float SegmentDistance(const glm::vec3& p, const glm::vec3& a, const glm::vec3& b) {
  const glm::vec3 ab = b - a;
  const float t = std::clamp(glm::dot(p - a, ab) / glm::dot(ab, ab), 0.0f, 1.0f);
  return glm::length(p - (a + t * ab));
}

// Far ends of the bones that start at each joint (children, else End Site).
std::vector<std::vector<glm::vec3>> BoneEnds(const Skeleton& s) {
  const std::vector<glm::vec3> rest = RestJointPositions(s);
  std::vector<std::vector<glm::vec3>> ends(s.JointCount());
  for (int j = 1; j < s.JointCount(); ++j) ends[s.parents[j]].push_back(rest[j]);
  for (int j = 0; j < s.JointCount(); ++j) {
    if (ends[j].empty() && s.end_sites_m[j]) ends[j].push_back(rest[j] + *s.end_sites_m[j]);
  }
  return ends;
}

TEST(BodyMesh, OnePrismPerBoneOfTheBodyModel) {
  const Skeleton s = body::StandardSkeleton(1.75);
  const BodyMesh mesh = BuildBodyMesh(s);
  // 15 parent-child bones plus the 5 End Sites (head, hands, feet).
  const int bones = 15 + 5;
  EXPECT_EQ(mesh.VertexCount(), bones * kBodyMeshVerticesPerBone);
  EXPECT_EQ(mesh.indices.size(), size_t(bones * kBodyMeshTrianglesPerBone * 3));
  EXPECT_EQ(mesh.normals.size(), mesh.positions_m.size());
  EXPECT_EQ(mesh.joints.size(), mesh.positions_m.size());
  for (uint32_t i : mesh.indices) ASSERT_LT(i, uint32_t(mesh.VertexCount()));
}

TEST(BodyMesh, EveryVertexHugsABoneOfItsJoint) {
  const Skeleton s = body::StandardSkeleton(1.75);
  const BodyMesh mesh = BuildBodyMesh(s);
  const std::vector<glm::vec3> rest = RestJointPositions(s);
  const auto ends = BoneEnds(s);
  for (int v = 0; v < mesh.VertexCount(); ++v) {
    const int j = mesh.joints[v];
    ASSERT_GE(j, 0);
    ASSERT_LT(j, s.JointCount());
    float nearest = INFINITY;
    for (const glm::vec3& end : ends[j]) nearest = std::min(nearest, SegmentDistance(mesh.positions_m[v], rest[j], end));
    // Half the largest thickness (8 cm) is 4 cm; a vertex weighted to the wrong joint is much farther.
    EXPECT_LE(nearest, 0.0401f) << "vertex " << v << " of joint " << s.names[j];
  }
}

TEST(BodyMesh, BoundingBoxIsTheRestExtent) {
  const Skeleton s = body::StandardSkeleton(1.75);
  const BodyMesh mesh = BuildBodyMesh(s);
  glm::vec3 rest_low(INFINITY), rest_high(-INFINITY), low(INFINITY), high(-INFINITY);
  const std::vector<glm::vec3> rest = RestJointPositions(s);
  for (int j = 0; j < s.JointCount(); ++j) {
    glm::vec3 tip = s.end_sites_m[j] ? rest[j] + *s.end_sites_m[j] : rest[j];
    rest_low = glm::min(rest_low, glm::min(rest[j], tip));
    rest_high = glm::max(rest_high, glm::max(rest[j], tip));
  }
  for (const glm::vec3& p : mesh.positions_m) {
    low = glm::min(low, p);
    high = glm::max(high, p);
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(low[a], rest_low[a], 0.045) << "axis " << a;
    EXPECT_NEAR(high[a], rest_high[a], 0.045) << "axis " << a;
  }
  EXPECT_NEAR(high.y - low.y, 1.75, 0.05);  // head top to toe
}

TEST(BodyMesh, NormalsAreUnitAndPointOutOfTheirBone) {
  const BodyMesh mesh = BuildBodyMesh(body::StandardSkeleton(1.75));
  for (int bone = 0; bone * kBodyMeshVerticesPerBone < mesh.VertexCount(); ++bone) {
    glm::vec3 centre(0);
    const int first = bone * kBodyMeshVerticesPerBone;
    for (int v = first; v < first + kBodyMeshVerticesPerBone; ++v) centre += mesh.positions_m[v];
    centre /= float(kBodyMeshVerticesPerBone);
    for (int t = bone * kBodyMeshTrianglesPerBone; t < (bone + 1) * kBodyMeshTrianglesPerBone; ++t) {
      const glm::vec3 a = mesh.positions_m[mesh.indices[3 * t]], b = mesh.positions_m[mesh.indices[3 * t + 1]],
                      c = mesh.positions_m[mesh.indices[3 * t + 2]];
      const glm::vec3 n = mesh.normals[mesh.indices[3 * t]];
      EXPECT_NEAR(glm::length(n), 1.0f, 1e-5f);
      EXPECT_GT(glm::dot(n, (a + b + c) / 3.0f - centre), 0) << "triangle " << t;
      EXPECT_GT(glm::dot(glm::cross(b - a, c - a), n), 0) << "triangle " << t << " winds clockwise";
    }
  }
}

TEST(BodyMesh, SkipsZeroLengthBonesAndTipsBareLeaves) {
  Skeleton s;
  s.names = {"Root", "A", "B", "C"};
  s.parents = {-1, 0, 1, 1};
  s.rest_offsets_m = {glm::vec3(0, 1, 0), glm::vec3(0, 0.5f, 0), glm::vec3(0), glm::vec3(0.3f, 0, 0)};
  s.end_sites_m.resize(4);
  ASSERT_TRUE(s.Validate());
  const BodyMesh mesh = BuildBodyMesh(s);
  // Bones: Root-A, A-C (A-B has zero length); leaves: B (no incoming bone: default tip up), C (tip along
  // its incoming bone).
  EXPECT_EQ(mesh.VertexCount(), 4 * kBodyMeshVerticesPerBone);
  std::vector<int> per_joint(4, 0);
  for (int j : mesh.joints) ++per_joint[j];
  EXPECT_EQ(per_joint[0], kBodyMeshVerticesPerBone);
  EXPECT_EQ(per_joint[1], kBodyMeshVerticesPerBone);
  EXPECT_EQ(per_joint[2], kBodyMeshVerticesPerBone);
  EXPECT_EQ(per_joint[3], kBodyMeshVerticesPerBone);
  float max_x = -INFINITY;
  for (const glm::vec3& p : mesh.positions_m) max_x = std::max(max_x, p.x);
  EXPECT_NEAR(max_x, 0.45f, 0.02f);  // C at x = 0.3, its tip half the incoming bone further
}

TEST(BodyMesh, ThicknessScalesWithTheSkeleton) {
  const BodyMesh small = BuildBodyMesh(body::StandardSkeleton(1.75));
  const BodyMesh big = BuildBodyMesh(body::StandardSkeleton(17.5));
  ASSERT_EQ(small.VertexCount(), big.VertexCount());
  for (int v = 0; v < small.VertexCount(); v += 7) {
    EXPECT_NEAR(glm::length(big.positions_m[v] - 10.0f * small.positions_m[v]), 0, 1e-4f);
  }
}

}  // namespace
}  // namespace vid2rig
