#include "converter/sign_solver.h"

#include <algorithm>
#include <cassert>
#include <limits>

#include "converter/lift.h"

namespace vid2rig {

SignPath SolveSigns(const SignProblem& p, const std::vector<std::array<double, body::kJointCount>>& abs_dz,
                    const LiftOptions& o) {
  const int frames = static_cast<int>(p.unary.size());
  const int n = p.states;
  SignPath result;
  if (frames == 0) return result;
  // Debug builds only (NDEBUG): the lift builds its six problems right.
  assert(n >= 1 && n <= kMaxSignStates && static_cast<int>(p.sign.size()) == n);
  assert(static_cast<int>(p.joint_z.size()) == frames && static_cast<int>(abs_dz.size()) >= frames);
  assert(std::all_of(p.joint_z.begin(), p.joint_z.end(),
                     [&](const std::vector<double>& z) { return static_cast<int>(z.size()) == n * p.joints; }));
  if (frames == 1) {
    const auto& u = p.unary[0];
    const double best = *std::min_element(u.begin(), u.end());
    result.state = {static_cast<int>(std::min_element(u.begin(), u.end()) - u.begin())};
    result.margin.emplace_back(n);
    for (int s = 0; s < n; ++s) result.margin[0][s] = u[s] - best;
    return result;
  }
  // Copies, so that the compiler need not reload them past every store into the cost rows.
  const double max_flip_dz_m = o.max_sign_flip_dz_m, hard_flip_cost = o.hard_flip_cost;
  const double acceleration_weight = o.acceleration_weight;
  const int joints = p.joints;
  const auto flip_cost = [&](int t, int a, int b) {
    double cost = 0;
    for (size_t i = 0; i < p.bones.size(); ++i) {
      if (p.sign[a][i] == p.sign[b][i]) continue;
      const int j = p.bones[i];
      cost += std::min(abs_dz[t - 1][j], abs_dz[t][j]) > max_flip_dz_m ? hard_flip_cost : 1e-4;
    }
    return cost;
  };
  const auto acceleration_cost = [&](int t, int c, int a, int b) {
    double cost = 0;
    const double* z0 = &p.joint_z[t - 2][c * joints];
    const double* z1 = &p.joint_z[t - 1][a * joints];
    const double* z2 = &p.joint_z[t][b * joints];
    for (int k = 0; k < joints; ++k) {
      const double acc = z2[k] - 2 * z1[k] + z0[k];
      cost += acc * acc;
    }
    return acceleration_weight * cost;
  };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int pairs = n * n;
  // backward[t][a * n + b]: best cost of frames t + 1.. given state a at t - 1 and b at t (t >= 1; 0 at the
  // last frame). One row from the next.
  std::vector<double> tail(pairs);  // what of frame t + 1's cost does not depend on the state at t - 1
  const auto backward_step = [&](int t, const double* next, double* row) {
    for (int b = 0; b < n; ++b) {
      for (int c = 0; c < n; ++c) tail[b * n + c] = p.unary[t + 1][c] + flip_cost(t + 1, b, c) + next[b * n + c];
    }
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        double best = kInf;
        for (int c = 0; c < n; ++c) best = std::min(best, acceleration_cost(t + 1, a, b, c) + tail[b * n + c]);
        row[a * n + b] = best;
      }
    }
  };
  // Memory is what bounds the clip length: the torso has 32 states, so a row is 1024 pairs (8 KB), and
  // keeping every frame's forward and backward rows and int back-pointers took 20 KB a frame of these arrays. So the
  // backward rows are kept only every kBlock frames (checkpoints), and each block's rows are computed again
  // from the checkpoint after it when the forward pass gets there (the backward work done twice); the
  // forward rows roll, and the back-pointers are bytes (1 KB a frame).
  constexpr int kBlock = 64;
  const auto is_checkpoint = [&](int t) { return t % kBlock == 0 || t == frames - 1; };
  std::vector<std::vector<double>> checkpoint((frames - 1) / kBlock + 2);  // [t / kBlock], and the last frame
  const auto checkpoint_row = [&](int t) -> std::vector<double>& {
    return t == frames - 1 ? checkpoint.back() : checkpoint[t / kBlock];
  };
  {
    std::vector<double> next(pairs, 0.0), row(pairs);
    checkpoint_row(frames - 1) = next;
    for (int t = frames - 2; t >= 1; --t) {
      backward_step(t, next.data(), row.data());
      if (is_checkpoint(t)) checkpoint_row(t) = row;
      std::swap(next, row);
    }
  }
  // The backward rows of the frames strictly between two checkpoints (first and last), from the later one.
  std::vector<double> block(static_cast<size_t>(std::min(kBlock, frames)) * pairs);
  int block_first = -1;
  const auto backward_row = [&](int t) -> const double* {
    if (is_checkpoint(t)) return checkpoint_row(t).data();
    const int first = t - t % kBlock, last = std::min(first + kBlock, frames - 1);  // last: a checkpoint
    if (first != block_first) {
      const double* next = checkpoint_row(last).data();
      for (int u = last - 1; u > first; --u) {
        double* row = &block[static_cast<size_t>(u - first) * pairs];
        backward_step(u, next, row);
        next = row;
      }
      block_first = first;
    }
    return &block[static_cast<size_t>(t - block_first) * pairs];
  };
  // forward[a * n + b]: best cost of frames 0..t with state a at t - 1 and b at t (t >= 1); back[t * n^2 +
  // a * n + b]: the state at t - 2 on that path (t >= 2). The min-marginals are taken as the pass goes.
  std::vector<double> forward(pairs), previous(pairs);
  std::vector<unsigned char> back(static_cast<size_t>(frames) * pairs);
  result.margin.assign(frames, std::vector<double>(n, kInf));
  double optimum = kInf;
  const auto add_margins = [&](int t) {
    const double* backward = backward_row(t);
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        const double through = forward[a * n + b] + backward[a * n + b] - optimum;
        result.margin[t][b] = std::min(result.margin[t][b], through);
        if (t == 1) result.margin[0][a] = std::min(result.margin[0][a], through);
      }
    }
  };
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) forward[a * n + b] = p.unary[0][a] + p.unary[1][b] + flip_cost(1, a, b);
  }
  // Every frame's best path through some (a, b) is the optimum; frame 1 gives it before the pass ends.
  const double* backward_1 = backward_row(1);
  for (int ab = 0; ab < pairs; ++ab) optimum = std::min(optimum, forward[ab] + backward_1[ab]);
  add_margins(1);
  for (int t = 2; t < frames; ++t) {
    std::swap(forward, previous);
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        double best = kInf;
        int best_c = 0;
        for (int c = 0; c < n; ++c) {
          const double total = previous[c * n + a] + acceleration_cost(t, c, a, b);
          if (total < best) best = total, best_c = c;
        }
        forward[a * n + b] = best + p.unary[t][b] + flip_cost(t, a, b);
        back[static_cast<size_t>(t) * pairs + a * n + b] = static_cast<unsigned char>(best_c);
      }
    }
    add_margins(t);
  }
  const int last = static_cast<int>(std::min_element(forward.begin(), forward.end()) - forward.begin());
  result.state.resize(frames);
  result.state[frames - 1] = last % n;
  result.state[frames - 2] = last / n;
  for (int t = frames - 1; t >= 2; --t) {
    result.state[t - 2] = back[static_cast<size_t>(t) * pairs + result.state[t - 1] * n + result.state[t]];
  }
  return result;
}

}  // namespace vid2rig
