// converter/tracker.h — pyramidal Lucas-Kanade tracking of the 14 tracked joints (notes.md §3), with the
// checks that keep a track honest: forward-backward error, appearance, silhouette, bone length, extremities.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "converter/hand_colour.h"
#include "converter/pose.h"

namespace vid2rig {

struct TrackerOptions {
  int window_px = 31;          // LK window; body points on clothing are low-texture, so larger than 21
  int pyramid_levels = 4;      // maxLevel of the pyramid
  int max_iterations = 30;            // LK iterations per pyramid level (cv::TermCriteria count)
  double epsilon = 0.01;              // LK stops when an iteration moves the point less than this, in pixels
  double min_eigen_threshold = 1e-4;  // LK drops a window whose gradient matrix's min eigenvalue / window area
                                      // is below this (OpenCV's minEigThreshold: a textureless patch)
  double max_forward_backward_px = 1.5;  // Kalal et al. 2010: round trip must come back this close
  // A round trip within this (and the appearance check passed) keeps the flow with confidence x
  // doubtful_confidence_factor instead of declaring the joint lost (0 = strict). 3 px: on the shared
  // synthetic clips 2D mean 2.29 -> 2.23 %, p95 7.65 -> 7.49 %; 6 px helps walk-perspective more but jump less.
  double max_forward_backward_doubtful_px = 3;
  float doubtful_confidence_factor = 0.9f;
  // A lost neck, shoulder or hip follows the tracked joints of its plate (neck and shoulders; the two hips):
  // their similarity transform when two are tracked (a reference too narrow, or turning or scaling too much
  // in one frame, leaves the joint at its prediction), the shift of one, and with none the mean shift of the
  // other plate's tracked joints.
  bool rigid_torso = true;
  // The neck and shoulders stay below the head: one whose height below it falls under this x its height
  // at the start (x the growth, below) has been dragged up by a raised arm, and is put back at its start
  // offset from the head, x the growth. A figure that shrinks with distance is not followed (the growth is
  // never below 1), so one at half its start size would trigger it.
  double min_below_head = 0.5;
  // Nor far below it: one lower than this x its start height below the head (x the growth) has been
  // dragged down by an arm swinging over it, and is raised to that height (y only); two lost hips, which
  // followed these joints, are raised by the mean raise of the tracked ones. 0: off.
  double max_below_head = 1.35;
  // A lost head (with a tracked neck), elbow, knee or ankle moves with its parent plus its decaying motion
  // relative to it.
  bool limb_follows_parent = true;
  // Illumination: LK runs on a locally normalised image ((I - local mean) / local std), which is invariant
  // to a gain and an offset of the brightness over this radius. 0 runs on the raw grey image.
  double normalise_sigma_px = 8;
  double normalise_std_floor = 4;  // grey levels; keeps flat regions from amplifying noise
  // Appearance: the patch at the new place must correlate with the patch at the old place (occlusion check).
  double min_appearance_ncc = 0.5;
  double min_texture_std = 3;      // patches flatter than this (normalised grey levels) are not judged
  // Re-seeding a lost joint: search its last good patch around the constant-velocity prediction.
  double reacquire_ncc = 0.8;
  int search_radius_px = 24;
  double lost_velocity_decay = 0.8;     // per lost frame, so a long occlusion does not fly away
  float lost_confidence_factor = 0.5f;  // confidence x this per lost frame
  float reacquired_confidence_factor = 0.8f;
  float confidence_gain = 0.2f;         // per well-tracked frame, up to the joint's start confidence
  // A joint moved by the bone, extremity, arm-end, hand-colour, two-feet, head or silhouette rule.
  float corrected_confidence_factor = 0.8f;
  // Silhouette: a joint outside the mask moves to the nearest mask pixel within this radius.
  int mask_search_px = 60;
  double bone_slack = 0.05;  // image bone may exceed image_bone_max_px by this fraction before clamping
  // A figure coming toward the camera grows in the image, and bounds in the first frame's pixels would hold
  // its limbs back (walk-perspective ends 1.26 x its first size). The bone bounds, end lengths, head offsets
  // and the figure height (so the arm-end width, the plates' spread and feet_ground too) are scaled by the
  // figure's growth: the smaller of two ratios over the start, each of which errs upward in its own way, the
  // tracked torso's length (neck -> hip centre, which has no bone bound; it drifts longer on a plain shirt,
  // 10 % on walk-across) and the silhouette's height (raised arms add to it). Each is the median over the
  // last growth_window_frames frames that had a mask, less growth_deadband, and never below 1: a lean or a
  // crouch shortens the figure without a change of scale. It is set at the start of each Track, from the
  // torso as last tracked. 0 frames, or no mask at Start: fixed bounds.
  int growth_window_frames = 15;
  double growth_deadband = 0.02;
  // Extremities (head, wrists, ankles): the silhouette's end in the limb direction is where a ray from the
  // joint along parent -> joint (and a fan of rays around it) leaves the mask. The joint is kept between
  // (1 - slack) and (1 + slack) x its end length (head centre -> top, wrist -> fingertip, ankle -> sole) +
  // tol from that end; a tracked joint is corrected for drift up to max_drift x end length, a lost one
  // always. A ray that stays in the mask (a hand in front of the torso) gives no end.
  double extremity_slack = 0.35;
  double extremity_tolerance_px = 3;
  double extremity_fan_deg = 15;        // rays at 0, +-fan/2, +-fan around the limb direction
  double extremity_max_drift = 1.5;
  // A tracked extremity whose limb (joint - parent) is shorter than this x the bone's image bound is not
  // corrected: the limb points at the camera, so its image direction says nothing about where the end is.
  double extremity_min_limb = 0.4;
  // Arm end (wrists): skin is low-texture, so LK slips onto the torso or a thigh. Rays from the elbow every
  // arm_ray_step_deg that leave the mask as a thin end (width <= arm_end_width x figure height, at hand
  // length before the exit) between min_reach and max_reach x (forearm + hand) mark where the hand is; the
  // wrist moves to the nearest such end (hand length before it) when it is farther than arm_end_snap x
  // hand length from it. No end (a hand in front of the body) keeps the track, and a wrist the hand colour
  // placed this frame is left alone.
  double arm_ray_step_deg = 5;
  double arm_end_width = 0.075;
  double arm_min_reach = 0.55, arm_max_reach = 1.1;
  double arm_end_snap = 0.6;
  // Rays within this of the elbow -> shoulder direction are not searched: from the elbow, the upper arm is a
  // thin end as well, and a slid wrist may be nearer to it than to the hand.
  double arm_upper_arm_cone_deg = 30;
  // Two feet: where the silhouette's lower legs (below feet_band x hip -> sole) are two separate blobs of
  // like area, both reaching within feet_ground x figure height of the sole, and both ankles sit on one of
  // them, the ankle that was lost more recently has followed the other leg (the legs cross in a side view,
  // and both shoes look alike); at a tie in when they were lost, the one under half the other's confidence,
  // when the other's is at least feet_tie_min_confidence; failing that, the one whose knee is over the empty
  // blob's shin while the other's is over the occupied one. It moves an ankle's height above the empty blob's
  // sole, onto its shin's axis (the middle of the sole without a shin in the band), and counts as tracked.
  bool two_feet = true;
  double feet_band = 0.6;
  double feet_ground = 0.12;
  double feet_min_area = 0.5;  // the smaller blob has at least this x the larger one's area
  double feet_tie_min_confidence = 0.05;  // (0-1) a tie moves an ankle only if the other's is at least this
  double feet_knee_tie_min_px = 1;  // the knees decide if their two pairings' summed x offsets differ by more
  // A lost knee over a tracked ankle (the ankle below the hip) is raised to this x the shank's image bound
  // above the ankle, before the bone and silhouette rules; 0: off. Of 0.25-0.8, 0.4 measured best: 0.6
  // gains more on jump but costs Xia old_13, and 0.7 and up cost dribble too.
  double knee_min_rise = 0.4;
  // A lost knee farther than this x the shank's image bound from the line through its hip and its tracked
  // (or placed) ankle, the leg hanging, has followed the other leg, and is moved sideways onto that line
  // (x only; after the rule above); 0: off.
  double knee_max_off_leg = 0.5;
  // Lost hips move sideways with their thighs. A thigh's axis is the line through the middles of its
  // silhouette's horizontal runs between the knee and the hip, using runs no wider than thigh_max_width x
  // figure height that do not also hold the other leg (one thigh, not both or the pelvis). A hip's x offset
  // from that axis is learnt while it is tracked; while it is lost, it is put back at that offset (x only),
  // if both knees are tracked and at least half a thigh bound below their hips and both thighs are read
  // this frame. 0: off.
  double thigh_max_width = 0.16;
  // A torso turning side-on narrows. When the silhouette's torso band (the narrowest run across the
  // shoulder -> hip line at 0.25-0.45 of the way down) is under turned_torso_ratio x its start width (x the
  // growth), the torso has turned past about 70 degrees at the default k (side-on; in general
  // acos(sqrt((t^2 - k^2) / (1 - k^2)))): lost shoulders, hips and neck are then
  // closed up to their start x offsets x cos(yaw), about the tracked partner or the band's middle (x only).
  // 0: off; else above side_on_torso_ratio.
  double turned_torso_ratio = 0.55;
  // k, the torso's side-on width over its frontal one (its cross-section an ellipse): a band ratio r gives
  // cos(yaw)^2 = (r^2 - k^2) / (1 - k^2). [0, 1).
  double side_on_torso_ratio = 0.45;
  // Side-on (the band above; so only with turned_torso_ratio > 0) and travelling sideways (the head's image
  // x over the last travel_window_frames frames moved at least min_travel_per_frame x the figure height a
  // frame: figure heights per frame, so it depends on the frame rate; 0.01 is 0.5 m/s at 30 fps for a
  // 1.75 m subject), a lost knee over a tracked or placed ankle, the leg hanging, goes where the start
  // frame's thigh and shank image lengths (x the growth) meet, in front of the hip -> ankle line: toward
  // the travel; confidence x corrected_confidence_factor.
  // false: off (min_travel_per_frame must stay > 0 either way). The travel is in image x, so a camera
  // panning with the walker shows none.
  bool side_on_knees_forward = true;
  double min_travel_per_frame = 0.01;  // > 0
  int travel_window_frames = 10;       // >= 1
  // The tracker runs backward in time (the pipeline's pass before its first usable frame): the head's
  // travel in the image is then the walk reversed, so the front is the other way.
  bool backward_in_time = false;
  // A lost wrist is re-seeded a hand length back from the tip of the hand-coloured blob within the arm's
  // reach (hand_colour.h), when the first frame's hands differ from the clothes; the arm-end and extremity
  // rules then leave it alone that frame. It still counts as lost (lost()), but when the colour put it on
  // its own hand (not a blob shared with the other) within the arm's reach of its shoulder (so that both
  // arm bounds can hold), the bone rule moves a lost elbow to it rather than it back to the elbow
  // (colour_wrist_pulls_elbow). A blob within other_hand_radius x hand length of the other wrist (tracked,
  // or placed on its own hand this frame) is the other hand's: taken only when there is no other blob,
  // and then shared.
  bool hand_colour = true;
  bool colour_wrist_pulls_elbow = true;
  double other_hand_radius = 0.5;  // x hand length; 0: no blob is the other hand's
  HandColourOptions hand_colour_options;
  bool Check() const;
};

class JointTracker {
 public:
  // image_bone_max_px[j]: upper bound of the image length of the bone joint j -> parent (= s * L), used to
  // catch drift; entries for the root are ignored. figure_height_px: the subject's height in the image (for
  // the end lengths); 0 derives it from the limb bounds.
  JointTracker(const TrackerOptions& options, const std::array<float, body::kJointCount>& image_bone_max_px,
               double figure_height_px = 0);

  // gray: CV_8UC1 (CV_8UC3 is converted). mask: CV_8U 0/255 silhouette, or empty. frame_bgr: the colour
  // frame (CV_8UC3) for the hand-colour cue, or empty to go without it.
  void Start(const cv::Mat& gray, const Pose2D& pose, const cv::Mat& mask, const cv::Mat& frame_bgr = {});

  // Tracks into the next frame (either direction in time). Builds each pyramid once per frame and reuses
  // it for the forward-backward check and as the next frame's "previous". Mask and frame_bgr may be empty.
  Pose2D Track(const cv::Mat& gray, const cv::Mat& mask, const cv::Mat& frame_bgr = {});

  // Whether Start learnt a hand colour distinct from the clothes (the cue is on).
  bool has_hand_colour() const { return hand_colour_.has_value(); }

  // Which joints failed the LK / forward-backward / appearance checks in the last Track and were re-seeded
  // by prediction (a joint that a rule placed instead, the head rule or the two-feet rule, counts as tracked).
  const std::array<bool, body::kJointCount>& lost() const { return lost_; }

 private:
  cv::Mat Prepare(const cv::Mat& gray) const;
  std::vector<cv::Mat> Pyramid(const cv::Mat& image) const;
  bool Reacquire(int joint, const cv::Mat& image, cv::Point2f centre, cv::Point2f* found) const;
  void KeepShouldersBelowTheHead(Pose2D* pose);
  void CapShouldersBelowTheHead(Pose2D* pose);
  void KeepLostKneesOnTheirLegs(Pose2D* pose);
  void KeepLostKneesInFront(Pose2D* pose);
  void KeepKneesAboveAnkles(Pose2D* pose);
  void KeepLostHipsOnThighs(const cv::Mat& mask, Pose2D* pose);
  void FollowTorsoPlates(Pose2D* pose);
  void NarrowTurnedTorso(const cv::Mat& mask, Pose2D* pose);
  void FollowParents(const std::array<cv::Point2f, body::kJointCount>& velocity_before, Pose2D* pose);
  void ApplyBoneLimits(Pose2D* pose);
  void ApplyExtremities(const cv::Mat& mask, Pose2D* pose);
  void ApplyArmEnds(const cv::Mat& mask, Pose2D* pose);
  void ApplyFeet(const cv::Mat& mask, const cv::Rect& extent, Pose2D* pose);
  void FollowGrowth(const Pose2D& pose, const cv::Rect& silhouette);
  void ApplyHandColour(const cv::Mat& frame_bgr, const cv::Mat& mask, Pose2D* pose);
  // The wrist no farther from its shoulder than the upper-arm and forearm bounds (with bone_slack) allow.
  bool WithinArmReach(const Pose2D& pose, int wrist) const;
  float BoneLimitPx(int child) const;  // the bone rule's limit: image_bone_max_px x growth x (1 + bone_slack)
  float ArmReachPx(int wrist) const;  // elbow -> fingertip at most in the image: forearm bound + hand
  void StoreTemplates(const cv::Mat& image, const Pose2D& pose, bool all);

  TrackerOptions options_;

  // The bounds at the start (first frame's pixels) and as scaled by the growth of the figure since.
  std::array<float, body::kJointCount> start_bone_max_px_;
  std::array<float, body::kJointCount> start_end_length_px_{};
  double start_figure_height_px_ = 0;
  std::array<float, body::kJointCount> image_bone_max_px_;
  std::array<float, body::kJointCount> end_length_px_{};  // joint -> silhouette end, extremities only
  double figure_height_px_ = 0;
  float growth_ = 1;  // image scale over the start's (>= 1)
  float start_torso_px_ = 0, start_silhouette_px_ = 0;
  // The last growth_window_frames frames' torso and silhouette-height ratios over the start, oldest first.
  std::vector<float> torso_over_start_, silhouette_over_start_;
  cv::Mat previous_image_;
  std::vector<cv::Mat> previous_pyramid_;
  Pose2D previous_pose_;
  std::array<float, body::kJointCount> start_confidence_{};
  std::array<cv::Point2f, body::kJointCount> velocity_px_{};
  std::array<cv::Mat, body::kJointCount> template_;  // last good patch (normalised image)
  std::array<bool, body::kJointCount> lost_{};
  std::array<int, body::kJointCount> frames_since_lost_{};  // Tracks since the joint was last lost
  std::array<cv::Point2f, body::kJointCount> start_from_head_px_{};  // joint - head at Start
  bool head_anchors_ = false;  // KeepShouldersBelowTheHead and CapShouldersBelowTheHead apply (set by Start)
  std::optional<HandColourModel> hand_colour_;  // learnt by Start
  std::array<bool, body::kJointCount> placed_by_colour_{};  // this Track's wrists re-seeded by hand colour
  std::array<bool, body::kJointCount> own_hand_by_colour_{};  // of those, on a blob not the other hand's
  // [left, right] hip x minus its thigh's axis x at the hip's height, image pixels, learnt while the hip is
  // tracked (KeepLostHipsOnThighs; reset by Start).
  std::array<std::optional<float>, 2> hip_x_from_thigh_axis_px_;
  // At Start (NarrowTurnedTorso): the torso band's silhouette width, image pixels; the left shoulder's and
  // left hip's x minus their pair's middle x; the neck's x minus the shoulders' middle x.
  float start_torso_width_px_ = 0;
  std::array<float, 2> start_left_from_middle_px_{};
  float start_neck_from_middle_px_ = 0;
  bool side_on_ = false;  // this Track's torso band is side-on (NarrowTurnedTorso)
  std::array<float, body::kJointCount> start_bone_px_{};  // joint -> parent image length at Start, pixels
  std::vector<float> head_x_history_px_;  // the head's x over the last travel_window_frames + 1 Tracks, oldest first
};

// Abdomen and chest image positions derived from the tracked ones (same rule as the first frame): both on
// the shoulder-centre -> hip-centre line, at the chest and navel proportions of skeleton/anthropometry.h.
void DeriveTorsoJoints(Pose2D* pose);

// Distance along the ray from `from_px` in the unit direction `unit` to the last mask pixel before the ray
// leaves the mask (3 pixels outside in a row), searched up to max_px; -1 if it does not leave by then or
// starts outside.
float RayExit(const cv::Mat& mask, cv::Point2f from_px, cv::Point2f unit, float max_px);

}  // namespace vid2rig
