#include "converter/sign_solver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "converter/lift.h"

namespace vid2rig {
namespace {

// The plain second-order Viterbi the solver must agree with: every frame's forward and backward tables
// kept whole (what SolveSigns did before its memory was cut), the min-marginals from both at the end.
SignPath ReferenceSolve(const SignProblem& p, const std::vector<std::array<double, body::kJointCount>>& abs_dz,
                        const LiftOptions& o) {
  const int frames = static_cast<int>(p.unary.size()), n = p.states;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  SignPath result;
  if (frames == 1) {
    const double best = *std::min_element(p.unary[0].begin(), p.unary[0].end());
    result.state = {static_cast<int>(std::min_element(p.unary[0].begin(), p.unary[0].end()) - p.unary[0].begin())};
    result.margin.emplace_back(n);
    for (int s = 0; s < n; ++s) result.margin[0][s] = p.unary[0][s] - best;
    return result;
  }
  const auto flip = [&](int t, int a, int b) {
    double cost = 0;
    for (size_t i = 0; i < p.bones.size(); ++i) {
      if (p.sign[a][i] == p.sign[b][i]) continue;
      const int j = p.bones[i];
      cost += std::min(abs_dz[t - 1][j], abs_dz[t][j]) > o.max_sign_flip_dz_m ? o.hard_flip_cost : 1e-4;
    }
    return cost;
  };
  const auto accel = [&](int t, int c, int a, int b) {
    double cost = 0;
    for (int k = 0; k < p.joints; ++k) {
      const double acc = p.joint_z[t][b * p.joints + k] - 2 * p.joint_z[t - 1][a * p.joints + k] +
                         p.joint_z[t - 2][c * p.joints + k];
      cost += acc * acc;
    }
    return o.acceleration_weight * cost;
  };
  std::vector<std::vector<double>> forward(frames, std::vector<double>(n * n, kInf));
  std::vector<std::vector<int>> back(frames, std::vector<int>(n * n, 0));
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) forward[1][a * n + b] = p.unary[0][a] + p.unary[1][b] + flip(1, a, b);
  }
  for (int t = 2; t < frames; ++t) {
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        double best = kInf;
        for (int c = 0; c < n; ++c) {
          const double total = forward[t - 1][c * n + a] + accel(t, c, a, b);
          if (total < best) best = total, back[t][a * n + b] = c;
        }
        forward[t][a * n + b] = best + p.unary[t][b] + flip(t, a, b);
      }
    }
  }
  std::vector<std::vector<double>> backward(frames, std::vector<double>(n * n, 0.0));
  for (int t = frames - 2; t >= 1; --t) {
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        double best = kInf;
        for (int c = 0; c < n; ++c) {
          best = std::min(best, accel(t + 1, a, b, c) + p.unary[t + 1][c] + flip(t + 1, b, c) + backward[t + 1][b * n + c]);
        }
        backward[t][a * n + b] = best;
      }
    }
  }
  const auto& last_row = forward[frames - 1];
  const int last = static_cast<int>(std::min_element(last_row.begin(), last_row.end()) - last_row.begin());
  const double optimum = last_row[last];
  result.state.resize(frames);
  result.state[frames - 1] = last % n;
  result.state[frames - 2] = last / n;
  for (int t = frames - 1; t >= 2; --t) result.state[t - 2] = back[t][result.state[t - 1] * n + result.state[t]];
  result.margin.assign(frames, std::vector<double>(n, kInf));
  for (int t = 1; t < frames; ++t) {
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        const double through = forward[t][a * n + b] + backward[t][a * n + b] - optimum;
        result.margin[t][b] = std::min(result.margin[t][b], through);
        if (t == 1) result.margin[0][a] = std::min(result.margin[0][a], through);
      }
    }
  }
  return result;
}

// A random problem over `bone_count` bones (2^bone_count states): |dz| that wanders in and out of the flip
// band, unary costs, and per-state joint depths, so flips, hard flips and acceleration all matter.
struct RandomProblem {
  SignProblem problem;
  std::vector<std::array<double, body::kJointCount>> abs_dz;
};

// With `stiff`, the first bone's |dz| never nears 0, so flipping it is a hard flip (hard_flip_cost).
RandomProblem MakeProblem(int frames, int bone_count, unsigned seed, bool stiff = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  RandomProblem r;
  SignProblem& p = r.problem;
  p.states = 1 << bone_count;
  p.joints = bone_count;
  for (int i = 0; i < bone_count; ++i) p.bones.push_back(1 + i);
  for (int s = 0; s < p.states; ++s) {
    auto& sign = p.sign.emplace_back();
    for (int i = 0; i < bone_count; ++i) sign.push_back((s >> i) & 1 ? -1 : 1);
  }
  std::vector<double> phase(bone_count);
  for (double& x : phase) x = 6.28 * unit(rng);
  for (int t = 0; t < frames; ++t) {
    auto& dz = r.abs_dz.emplace_back();
    dz.fill(0);
    for (int i = 0; i < bone_count; ++i) dz[1 + i] = 0.15 * std::abs(std::sin(0.07 * t + phase[i])) + 0.01 * unit(rng);
    if (stiff) dz[1] = 0.1 + 0.02 * unit(rng);
    auto& unary = p.unary.emplace_back();
    auto& z = p.joint_z.emplace_back();
    for (int s = 0; s < p.states; ++s) {
      unary.push_back(unit(rng) < 0.3 ? 0.2 * unit(rng) : 0.0);
      // The stiff bone is pulled to one sign in the first half and the other in the second, so a long
      // clip's best path pays a hard flip in the middle.
      if (stiff && (p.sign[s][0] > 0) == (2 * t < frames)) unary.back() += 0.1;
      double depth = 0;
      for (int i = 0; i < bone_count; ++i) z.push_back(depth += p.sign[s][i] * dz[1 + i]);
    }
  }
  return r;
}

// Solves one random problem both ways: the same states, and every margin within 1e-9 (a NaN fails).
void ExpectAgreesWithTheReference(int frames, int bone_count, bool stiff, const LiftOptions& options) {
  const RandomProblem r = MakeProblem(frames, bone_count, 100 * frames + bone_count, stiff);
  const SignPath solved = SolveSigns(r.problem, r.abs_dz, options);
  const SignPath reference = ReferenceSolve(r.problem, r.abs_dz, options);
  const std::string what = std::to_string(frames) + " frames, " + std::to_string(r.problem.states) + " states" +
                           (stiff ? ", one stiff bone" : "");
  ASSERT_EQ(solved.state, reference.state) << what;
  ASSERT_EQ(solved.margin.size(), reference.margin.size()) << what;
  int off = 0;
  for (int t = 0; t < frames; ++t) {
    ASSERT_EQ(solved.margin[t].size(), reference.margin[t].size()) << what;
    for (int s = 0; s < r.problem.states; ++s) off += !(std::abs(solved.margin[t][s] - reference.margin[t][s]) <= 1e-9);
  }
  EXPECT_EQ(off, 0) << what;
}

// Clip lengths around the solver's 64-frame checkpoint blocks (and a last frame on one): 1-257 frames with
// 2 and 4 states, 1-130 with 32 (the reference is slow there); with and without a bone that can only flip
// at the hard cost, which then shapes the other states' margins.
TEST(SignSolver, AgreesWithThePlainViterbiOnAnyClipLength) {
  LiftOptions options;
  options.hard_flip_cost = 3;  // low enough that paths through the stiff bone's other sign are finite and vary
  for (int bone_count : {1, 2, 5}) {
    for (int frames : {1, 2, 3, 4, 63, 64, 65, 66, 127, 128, 129, 130, 200, 257}) {
      if (bone_count == 5 && frames > 130) continue;
      for (bool stiff : {false, true}) ExpectAgreesWithTheReference(frames, bone_count, stiff, options);
    }
  }
}

// The chosen path is the optimum: its margins are 0, and every other state's is not below it.
TEST(SignSolver, TheChosenStateHasTheLeastMargin) {
  const RandomProblem r = MakeProblem(150, 5, 3);
  const SignPath solved = SolveSigns(r.problem, r.abs_dz, LiftOptions{});
  for (int t = 0; t < 150; ++t) {
    EXPECT_NEAR(solved.margin[t][solved.state[t]], 0, 1e-9) << t;
    for (int s = 0; s < r.problem.states; ++s) EXPECT_GE(solved.margin[t][s], -1e-9) << t;
  }
}

}  // namespace
}  // namespace vid2rig
