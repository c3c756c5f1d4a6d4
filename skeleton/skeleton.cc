#include "skeleton/skeleton.h"

#include <cmath>
#include <unordered_set>

#include <fmt/format.h>

namespace vid2rig {
namespace {

// Names go into JSON (glTF, joints files), which must be UTF-8.
bool IsValidUtf8(std::string_view text) {
  size_t i = 0;
  while (i < text.size()) {
    const unsigned char c = text[i];
    const int extra = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xE ? 2 : (c >> 3) == 0x1E ? 3 : -1;
    if (extra < 0 || i + extra >= text.size() + (extra == 0 ? 1 : 0)) return false;
    for (int k = 1; k <= extra; ++k) {
      if (i + k >= text.size() || (static_cast<unsigned char>(text[i + k]) >> 6) != 0x2) return false;
    }
    i += extra + 1;
  }
  return true;
}

}  // namespace

int Skeleton::Find(std::string_view name) const {
  for (int i = 0; i < JointCount(); ++i) {
    if (names[i] == name) return i;
  }
  return -1;
}

std::vector<int> Skeleton::Children(int joint) const {
  std::vector<int> children;
  for (int i = joint + 1; i < JointCount(); ++i) {
    if (parents[i] == joint) children.push_back(i);
  }
  return children;
}

Status Skeleton::Validate() const {
  const size_t n = names.size();
  if (n == 0) return MakeError(ErrorKind::kInput, "skeleton has no joints");
  if (parents.size() != n || rest_offsets_m.size() != n || end_sites_m.size() != n) {
    return MakeError(ErrorKind::kInternal, "skeleton arrays have different sizes");
  }
  if (n > 32767) return MakeError(ErrorKind::kInput, "skeleton has more than 32767 joints");
  if (parents[0] != -1) return MakeError(ErrorKind::kInput, "skeleton's first joint is not the root");
  std::unordered_set<std::string_view> seen;
  for (size_t i = 0; i < n; ++i) {
    if (i > 0 && (parents[i] < 0 || parents[i] >= static_cast<int>(i))) {
      return MakeError(ErrorKind::kInput,
                       fmt::format("joint '{}' breaks depth-first order (parent {})", names[i], parents[i]));
    }
    if (names[i].empty()) return MakeError(ErrorKind::kInput, fmt::format("joint {} has no name", i));
    if (!IsValidUtf8(names[i])) return MakeError(ErrorKind::kInput, fmt::format("joint {} has a name that is not UTF-8", i));
    if (!seen.insert(names[i]).second) {
      return MakeError(ErrorKind::kInput, fmt::format("joint name '{}' is used twice", names[i]));
    }
    const glm::vec3& o = rest_offsets_m[i];
    if (!std::isfinite(o.x) || !std::isfinite(o.y) || !std::isfinite(o.z)) {
      return MakeError(ErrorKind::kInput, fmt::format("joint '{}' has a non-finite offset", names[i]));
    }
  }
  return {};
}

std::vector<glm::vec3> RestJointPositions(const Skeleton& skeleton) {
  std::vector<glm::vec3> joint_in_world_m(skeleton.JointCount());
  for (int i = 0; i < skeleton.JointCount(); ++i) {
    const int parent = skeleton.parents[i];
    joint_in_world_m[i] = skeleton.rest_offsets_m[i] + (parent < 0 ? glm::vec3(0) : joint_in_world_m[parent]);
  }
  return joint_in_world_m;
}

glm::vec3 RestExtentM(const Skeleton& skeleton) {
  const std::vector<glm::vec3> joints = RestJointPositions(skeleton);
  if (joints.empty()) return glm::vec3(0);
  glm::vec3 low = joints[0], high = joints[0];
  for (int j = 0; j < skeleton.JointCount(); ++j) {
    low = glm::min(low, joints[j]);
    high = glm::max(high, joints[j]);
    if (skeleton.end_sites_m[j]) {
      low = glm::min(low, joints[j] + *skeleton.end_sites_m[j]);
      high = glm::max(high, joints[j] + *skeleton.end_sites_m[j]);
    }
  }
  return high - low;
}

}  // namespace vid2rig
