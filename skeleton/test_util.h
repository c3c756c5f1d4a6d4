// skeleton/test_util.h — shared helpers for tests: random but smooth body-model motion with known truth.
#pragma once

#include <cmath>
#include <random>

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

}  // namespace vid2rig::testing
