// skeleton/test_util.h — shared helpers for tests: random but smooth body-model motion with known truth.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "skeleton/animation.h"
#include "skeleton/body_model.h"

namespace vid2rig::testing {

// A body-model take whose every joint turns smoothly (sums of sines with random phases, up to
// `amplitude_rad` per axis) while the root walks along +X; deterministic for a given seed.
inline Take SmoothRandomBodyTake(int frames, double amplitude_rad, unsigned seed, double height_m = 1.75) {
  Take take;
  take.skeleton = body::StandardSkeleton(height_m);
  take.subject_height_m = height_m;
  Animation& a = take.animation;
  a.fps = 30;
  a.frame_count = frames;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI), speed(0.5, 2.0), unit(-1, 1);
  const int joints = take.skeleton.JointCount();
  std::vector<glm::dvec3> phases(joints), speeds(joints), scales(joints);
  for (int j = 0; j < joints; ++j) {
    phases[j] = {phase(rng), phase(rng), phase(rng)};
    speeds[j] = {speed(rng), speed(rng), speed(rng)};
    scales[j] = {unit(rng), unit(rng), unit(rng)};
  }
  for (int f = 0; f < frames; ++f) {
    const double t = f / a.fps;
    a.root_translations_m.emplace_back(0.8 * t, 1.05 + 0.03 * std::sin(4 * t), 0.1 * std::sin(t));
    for (int j = 0; j < joints; ++j) {
      const glm::dvec3 angle = amplitude_rad * scales[j] *
                               glm::dvec3(std::sin(speeds[j].x * t + phases[j].x), std::sin(speeds[j].y * t + phases[j].y),
                                          std::sin(speeds[j].z * t + phases[j].z));
      const glm::quat q = glm::angleAxis(float(angle.x), glm::vec3(1, 0, 0)) *
                          glm::angleAxis(float(angle.y), glm::vec3(0, 1, 0)) *
                          glm::angleAxis(float(angle.z), glm::vec3(0, 0, 1));
      a.local_rotations.push_back(glm::normalize(q));
    }
  }
  return take;
}

// Smooth motion with large turns for any skeleton: each joint rotates about a slowly tumbling axis by
// up to about `max_angle_deg`, while the root wanders; deterministic for a given seed.
inline Animation TumblingAnimation(const Skeleton& skeleton, int frame_count, unsigned seed, double max_angle_deg,
                                   double fps = 30) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int joints = skeleton.JointCount();
  Animation animation;
  animation.fps = fps;
  animation.frame_count = frame_count;
  std::vector<glm::dvec3> phase(joints), rate(joints);
  std::vector<double> amplitude_deg(joints);
  for (int j = 0; j < joints; ++j) {
    phase[j] = 3.0 * glm::dvec3(uniform(random), uniform(random), uniform(random));
    rate[j] = 0.1 + 0.1 * glm::dvec3(uniform(random), uniform(random), uniform(random));
    amplitude_deg[j] = max_angle_deg * (0.6 + 0.4 * uniform(random));
  }
  for (int f = 0; f < frame_count; ++f) {
    animation.root_translations_m.push_back(glm::vec3(0.5 * std::sin(0.1 * f), 1.0 + 0.1 * std::cos(0.2 * f), 0.03 * f));
    for (int j = 0; j < joints; ++j) {
      const glm::dvec3 angle = phase[j] + static_cast<double>(f) * rate[j];
      const glm::vec3 axis = glm::normalize(glm::vec3(std::sin(angle.x), std::cos(angle.y), std::sin(angle.z) + 0.3));
      const float radians = static_cast<float>(glm::radians(amplitude_deg[j] * std::sin(0.15 * f + phase[j].x)));
      animation.local_rotations.push_back(glm::angleAxis(radians, axis));
    }
  }
  return animation;
}

}  // namespace vid2rig::testing
