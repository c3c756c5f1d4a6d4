// converter/tracker.h — pyramidal Lucas-Kanade tracking of the 14 tracked joints (notes.md §3), with the
// checks that keep a track honest: forward-backward error, appearance, silhouette, bone length, extremities.
#pragma once

#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "converter/pose.h"

namespace vid2rig {

struct TrackerOptions {
  int window_px = 31;          // LK window; body points on clothing are low-texture, so larger than 21
  int pyramid_levels = 4;      // maxLevel of the pyramid
  int max_iterations = 30;
  double epsilon = 0.01;
  double min_eigen_threshold = 1e-4;
  double max_forward_backward_px = 1.5;  // Kalal et al. 2010: round trip must come back this close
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
  float corrected_confidence_factor = 0.8f;  // a joint moved by the bone or extremity rule
  // Silhouette: a joint outside the mask moves to the nearest mask pixel within this radius.
  int mask_search_px = 60;
  double bone_slack = 0.05;  // image bone may exceed image_bone_max_px by this fraction before clamping
  // Extremities (head, wrists, ankles): the joint may be at most (1 + slack) x its end length + tol from
  // the silhouette's extremal point in the limb direction; the rule fixes drift up to max_drift x end length.
  double extremity_slack = 0.5;
  double extremity_tolerance_px = 4;
  double extremity_cone_cos = 0.8;  // ~37 degrees around the parent -> joint direction
  double extremity_max_drift = 1.5;
  bool Check() const;
};

class JointTracker {
 public:
  // image_bone_max_px[j]: upper bound of the image length of the bone joint j -> parent (= s * L), used to
  // catch drift; entries for the root are ignored.
  JointTracker(const TrackerOptions& options, const std::array<float, body::kJointCount>& image_bone_max_px);

  // gray: CV_8UC1 (CV_8UC3 is converted). mask: CV_8U 0/255 silhouette, or empty.
  void Start(const cv::Mat& gray, const Pose2D& pose, const cv::Mat& mask);

  // Tracks into the next frame (either direction in time). Builds each pyramid once per frame and reuses
  // it for the forward-backward check and as the next frame's "previous". Mask may be empty.
  Pose2D Track(const cv::Mat& gray, const cv::Mat& mask);

  // Which joints failed the LK / forward-backward / appearance checks in the last Track (re-seeded).
  const std::array<bool, body::kJointCount>& lost() const { return lost_; }

 private:
  cv::Mat Prepare(const cv::Mat& gray) const;
  std::vector<cv::Mat> Pyramid(const cv::Mat& image) const;
  bool Reacquire(int joint, const cv::Mat& image, cv::Point2f centre, cv::Point2f* found) const;
  void ApplyBoneLimits(Pose2D* pose);
  void ApplyExtremities(const cv::Mat& mask, Pose2D* pose);
  void StoreTemplates(const cv::Mat& image, const Pose2D& pose, bool all);

  TrackerOptions options_;
  std::array<float, body::kJointCount> image_bone_max_px_;
  std::array<float, body::kJointCount> end_length_px_{};  // joint -> silhouette tip, extremities only
  cv::Mat previous_image_;
  std::vector<cv::Mat> previous_pyramid_;
  Pose2D previous_pose_;
  std::array<float, body::kJointCount> start_confidence_{};
  std::array<cv::Point2f, body::kJointCount> velocity_px_{};
  std::array<cv::Mat, body::kJointCount> template_;  // last good patch (normalised image)
  std::array<bool, body::kJointCount> lost_{};
};

// Abdomen and chest image positions derived from the tracked ones (same rule as the first frame): both on
// the shoulder-centre -> hip-centre line, at the chest and navel proportions of skeleton/anthropometry.h.
void DeriveTorsoJoints(Pose2D* pose);

// Image positions of a joint's silhouette tip: the mask contour point farthest from `from_px` within the
// cone of cosine `cone_cos` around `direction`, no farther than `max_distance_px` from it and no farther
// than `max_offset_px` from the line through it along `direction`. False if none.
bool SilhouetteTip(const std::vector<cv::Point>& contour, cv::Point2f from_px, cv::Point2f direction,
                   double cone_cos, double max_distance_px, double max_offset_px, cv::Point2f* tip_px);

}  // namespace vid2rig
