// converter/sign_solver.h — the choice of every bone's depth sign over a clip, for one body part at a time
// (docs/depth-and-tracking.md, "Sign of Δz"). Internal to the lift (lift.cc); its own file so that the
// solver can be tested against a plain reference on problems of any size.
#pragma once

#include <array>
#include <vector>

#include "skeleton/body_model.h"

namespace vid2rig {

struct LiftOptions;  // converter/lift.h: the flip and continuity costs

// Back-pointers are kept as bytes.
inline constexpr int kMaxSignStates = 256;

// A binary choice of depth signs over the frames of one body part: each state gives every bone of the part
// a sign and every joint of the part a z; the solver picks one state per frame.
struct SignProblem {
  int states = 0;
  std::vector<int> bones;               // joint index of each bone (bone = joint -> parent)
  std::vector<std::vector<int>> sign;   // [state][bone] +-1
  std::vector<std::vector<double>> unary;                 // [frame][state]: angle limits and priors
  int joints = 0;                                         // joints of the part given a z by each state
  std::vector<std::vector<double>> joint_z;               // [frame][state * joints + k]: z of the part's joints, metres
};

// The chosen state of every frame, and the min-marginals: margin[t][s] is the cost of the best path that
// is in state s at frame t, minus the cost of the best path overall (0 for the chosen state). Costs are
// unitless: radians of limit violation and weighted squared accelerations, as in LiftOptions.
struct SignPath {
  std::vector<int> state;
  std::vector<std::vector<double>> margin;
};

// Second-order Viterbi: the cost of a path is the sum of unary costs, of flip costs (a bone's sign may change
// only where its |dz| is below options.max_sign_flip_dz_m in one of the two frames, else
// options.hard_flip_cost) and of options.acceleration_weight x the squared z acceleration of the part's
// joints (so a bone passing through the image plane keeps going instead of bouncing back). A backward pass
// gives the min-marginals. abs_dz: [frame][joint] |dz| in metres. Needs 1 <= states <= kMaxSignStates and
// joint_z[t].size() == states * joints in every frame.
SignPath SolveSigns(const SignProblem& problem, const std::vector<std::array<double, body::kJointCount>>& abs_dz,
                    const LiftOptions& options);

}  // namespace vid2rig
