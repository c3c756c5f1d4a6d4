#include "skeleton/euler.h"

#include <random>

#include <gtest/gtest.h>

namespace vid2rig {
namespace {

float AngleBetween(const glm::quat& a, const glm::quat& b) {
  return 2 * std::acos(std::min(1.0f, std::abs(glm::dot(glm::normalize(a), glm::normalize(b)))));
}

TEST(Euler, ComposesChannelsInListedOrder) {
  const char zxy[] = {'Z', 'X', 'Y'};
  const double degrees[] = {30, 45, 60};
  const glm::quat q = QuatFromEulerDegrees(zxy, degrees);
  const glm::quat expected = glm::angleAxis(glm::radians(30.f), glm::vec3(0, 0, 1)) *
                             glm::angleAxis(glm::radians(45.f), glm::vec3(1, 0, 0)) *
                             glm::angleAxis(glm::radians(60.f), glm::vec3(0, 1, 0));
  EXPECT_LT(AngleBetween(q, expected), 1e-5);
  // Order matters: XYZ of the same numbers is another rotation.
  const char xyz[] = {'X', 'Y', 'Z'};
  EXPECT_GT(AngleBetween(QuatFromEulerDegrees(xyz, degrees), expected), 0.1);
}

TEST(Euler, ZxyRoundTripsRandomRotationsIncludingGimbalLock) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-180, 180);
  const char zxy[] = {'Z', 'X', 'Y'};
  for (int i = 0; i < 2000; ++i) {
    double d[3] = {angle(rng), angle(rng) / 2, angle(rng)};
    if (i % 10 == 0) d[1] = (i % 20 == 0) ? 90 : -90;  // gimbal lock
    const glm::quat q = QuatFromEulerDegrees(zxy, d);
    const glm::dvec3 back = EulerZxyDegreesFromQuat(q, nullptr);
    const double e[3] = {back.x, back.y, back.z};
    EXPECT_LT(AngleBetween(QuatFromEulerDegrees(zxy, e), q), 2e-3) << i;
  }
}

TEST(Euler, StaysContinuousAcrossTheWrap) {
  // A joint spinning about Y past 180°: the curve must keep climbing, not jump by 360°.
  const char zxy[] = {'Z', 'X', 'Y'};
  glm::dvec3 previous(0);
  for (int step = 0; step <= 72; ++step) {
    const double d[3] = {10, 20, step * 5.0};
    const glm::quat q = QuatFromEulerDegrees(zxy, d);
    const glm::dvec3 now = EulerZxyDegreesFromQuat(q, step ? &previous : nullptr);
    if (step) EXPECT_LT(glm::length(now - previous), 10.0) << step;
    const double e[3] = {now.x, now.y, now.z};
    EXPECT_LT(AngleBetween(QuatFromEulerDegrees(zxy, e), q), 2e-3);
    previous = now;
  }
  EXPECT_NEAR(previous.z, 360.0, 1e-3);
}

}  // namespace
}  // namespace vid2rig
