#include "skeleton/euler.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/constants.hpp>
#include <glm/mat3x3.hpp>

namespace vid2rig {

glm::quat QuatFromEulerDegrees(std::span<const char> axes, std::span<const double> degrees) {
  glm::dquat q(1, 0, 0, 0);
  for (size_t i = 0; i < axes.size() && i < degrees.size(); ++i) {
    const glm::dvec3 axis(axes[i] == 'X', axes[i] == 'Y', axes[i] == 'Z');
    q = q * glm::angleAxis(glm::radians(degrees[i]), axis);
  }
  return glm::quat(glm::normalize(q));
}

namespace {

double Wrap(double value_deg, double near_deg) {
  return value_deg + 360.0 * std::round((near_deg - value_deg) / 360.0);
}

}  // namespace

glm::dvec3 EulerZxyDegreesFromQuat(const glm::quat& rotation, const glm::dvec3* previous) {
  // R = Rz Rx Ry gives m[2][1] = sin x (row 2, col 1), m[2][0] = -cos x sin y, m[2][2] = cos x cos y,
  // m[0][1] = -sin z cos x, m[1][1] = cos z cos x.
  const glm::dmat3 m = glm::mat3_cast(glm::normalize(glm::dquat(rotation)));
  const auto at = [&m](int row, int col) { return m[col][row]; };  // glm is column-major
  // cos x from the other two entries of the row, not from sqrt(1 - sin²x): exact close to the lock,
  // where y and z stay well defined by atan2 of two small numbers of the same scale.
  const double cx = std::hypot(at(2, 0), at(2, 2));
  double x = std::atan2(at(2, 1), cx), y, z;
  if (cx > 1e-12) {
    y = std::atan2(-at(2, 0), at(2, 2));
    z = std::atan2(-at(0, 1), at(1, 1));
  } else {  // gimbal lock: only z + y (or z - y) is defined; put it all in z
    y = 0;
    z = std::atan2(at(1, 0), at(0, 0));
  }
  glm::dvec3 zxy = glm::degrees(glm::dvec3(z, x, y));
  if (!previous) return zxy;
  // The mirrored solution (z + 180, 180 - x, y + 180) is the same rotation.
  glm::dvec3 mirrored(zxy.x + 180.0, 180.0 - zxy.y, zxy.z + 180.0);
  const auto near = [previous](glm::dvec3 v) {
    return glm::dvec3(Wrap(v.x, previous->x), Wrap(v.y, previous->y), Wrap(v.z, previous->z));
  };
  zxy = near(zxy);
  mirrored = near(mirrored);
  const auto distance = [previous](glm::dvec3 v) { return glm::length(v - *previous); };
  return distance(mirrored) < distance(zxy) ? mirrored : zxy;
}

}  // namespace vid2rig
