// converter/lift.h — scaled-orthographic depth (paper eqs. 4-8, Taylor 2000; notes.md §2), with the sign
// of every bone's depth decided over the whole clip (docs/depth-and-tracking.md).
#pragma once

#include <array>
#include <vector>

#include "converter/pose.h"
#include "skeleton/status.h"

namespace vid2rig {

struct LiftOptions {
  double max_sign_flip_dz_m = 0.03;  // a bone may change its depth sign only where |dz| is below this
  double angle_limit_weight = 1.0;   // cost per radian of joint-angle-limit violation
  double acceleration_weight = 20;   // cost per (m / frame^2)^2 of joint z acceleration (continuity)
  // Off by default: on the shared synthetic clips both made the result worse (docs/depth-and-tracking.md).
  double rigidity_weight = 0;        // cost per 5 cm RMS of the torso's departure from a rigid turn
  double prior_weight = 0;           // weak priors: torso leans forward, limbs in front of the body
  // Balance: a standing person leans back at most this far from upright (abdomen -> neck against the
  // image's vertical, backward = away from the facing side) before falling, but bends forward to 90
  // degrees and more. Beyond it, angle_limit_weight per radian, like a joint limit. Only in frames where
  // the body is on its feet (neck above the abdomen, ankles a third of a leg or more below the hips).
  // 90 or more: off.
  double max_back_lean_deg = 30;
  double hard_flip_cost = 1e3;       // a flip where |dz| is large (effectively forbidden)
  // A run of frames whose sign is decided by less than this (the best path with the other sign costs at
  // most this much more: limits, priors and continuity) keeps only `undecided_sign_scale` of its |dz|: a
  // guessed sign is worse than none.
  double min_sign_evidence = 0.05;
  double undecided_sign_scale = 0;
  // Tracking noise near d = s L gives large false |dz| (d|dz|/dd -> infinity). A bone's image length d
  // is read as d / (1 - deadband): the first `deadband` of foreshortening gives no depth. The torso and
  // head, nearly fronto-parallel in these clips and tracked with a few pixels of noise, need it most.
  double torso_deadband = 0.1;
  double limb_deadband = 0;  // 0.1 (first session): jump from truth 2D 92 -> 68 mm but byebye 15 -> 40 mm
  // A limb bone's image length is read this much longer (metres at the subject): tracked limb joints
  // drift a few centimetres, and at d = s L every centimetre of it is ~10 cm of false |dz|. Sized for
  // this tracker's drift (6 cm until the sixth session; 9 cm lowered MPJPE on 15 of the 17 benchmark
  // clips), it costs depth from exact 2D (dribble 40 -> 67 mm), and a limb bone within acos(1 - margin / L)
  // of the image plane gets none: ~37 degrees for thigh and shank, ~50 for the forearm
  // (docs/depth-and-tracking.md). 0 for exact 2D; lower it as tracking improves.
  double limb_noise_margin_m = 0.09;
  // People walk forward: while the abdomen travels sideways in the image faster than `min_travel_speed_mps`,
  // the shoulder and hip lines turn so that the subject's left side is the far one when travelling right
  // (left = up x forward). Cost per 5 cm of each shoulder's or hip's depth (from its parent) against that,
  // full at `full_travel_speed_mps`.
  double travel_weight = 1;
  double min_travel_speed_mps = 0.25;
  double full_travel_speed_mps = 0.6;
  double travel_window_s = 0.5;       // speeds from the abdomen's image x this far either side
  bool Check() const;
};

struct BodyScale {
  double pixels_per_metre = 0;
  std::array<double, body::kJointCount> bone_length_m{};  // joint -> parent; 0 for the root
  // Image point of the world origin: x = 0 at the first frame's abdomen, y = 0 at its floor.
  double origin_u_px = 0;
  double floor_v_px = 0;
  // [frame] the subject's image scale relative to the first frame (a subject walking toward a perspective
  // camera grows): empty = 1 throughout, else one finite positive value per pose.
  std::vector<double> scale_over_first;
};

// s from the first frame's image height of the figure (head centre to ankles) and the subject height; each
// frame's scale over it from the torso's and legs' image lengths over theirs in the (upright) first frame;
// bone lengths from the first frame's image bones / s, raised to the 95th percentile over the clip of the
// image length / (s x that frame's ratio) (Taylor's bound, robust to a few bad frames).
BodyScale EstimateBodyScale(const std::vector<Pose2D>& poses, double subject_height_m, int first_frame);

// Per frame: the lifted pose, and which bones had d > s L (dz clamped to 0).
struct LiftResult {
  std::vector<Pose3D> poses;
  std::vector<std::array<bool, body::kJointCount>> clamped;  // [frame][joint]: bone joint -> parent
  std::vector<std::array<double, body::kJointCount>> abs_dz_m;  // [frame][joint]
};

// All frames at once (offline): x, y from the image in metres (y up), the abdomen at z = 0 in every frame,
// per-bone |dz| = sqrt(L^2 - d^2/s^2) (0 where d > s L) and its sign decided by joint-angle limits, torso
// priors and temporal continuity (a second-order Viterbi per body part).
// `frames_per_second` is the poses' frame rate (the video's), for speeds in m/s.
Expected<LiftResult> LiftSequenceDetailed(const std::vector<Pose2D>& poses, double frames_per_second,
                                          const BodyScale& scale, Facing facing, const LiftOptions& options);
Expected<std::vector<Pose3D>> LiftSequence(const std::vector<Pose2D>& poses, double frames_per_second,
                                           const BodyScale& scale, Facing facing, const LiftOptions& options);

}  // namespace vid2rig
