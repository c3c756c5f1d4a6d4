// converter/first_frame_joints.h — the 16 joints of an upright person from their silhouette alone.
//
// The paper's method (H from the silhouette's extent, a centre line, joints at anthropometric heights,
// limb positions from the outline's crossings with horizontal lines, read as the filled mask's row runs:
// the exact boundary, with no polyline tolerance to choose; contour.h has the paper's chain code and
// polyline) with the corrected constants of
// skeleton/anthropometry.h, and three extensions that the paper's fixed heights get wrong:
//   - arms anywhere from hanging (~10 deg) to a T-pose (90 deg): each arm is followed from the shoulder
//     along the outermost direction that stays inside the silhouette for most of an arm's length;
//   - legs apart or together: each shank's centre line is fitted to the silhouette's crossings below the
//     knee and extended up to the hip;
//   - the hip height comes from the crotch (top of the gap between the legs) when there is one, since
//     leg length varies more between people than the table suggests.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

#include "converter/pose.h"
#include "skeleton/status.h"

namespace vid2rig {

struct FirstFrameOptions {
  int min_height_px = 64;           // a smaller silhouette is too coarse to place 16 joints
  double min_symmetry = 0.55;       // IoU of the silhouette with its mirror image about the centre line
  double max_lean = 0.10;           // |head x - feet x| / H for an upright body
  double crotch_to_hip = 0.06;      // x H: hip joint (trochanter, 0.53 H) above the crotch (~0.47 H)
  // A crotch lower than this (x H above the floor) is hidden by clothing or a coarse figure: ignored.
  double min_crotch_height = 0.42;
  // Hip height (x H above the floor) when there is no usable crotch. Winter's trochanter is 0.53 H, but
  // the hip joint centres of mocap skeletons sit higher: 0.57-0.61 H in the CMU, Xia and Bandai
  // skeletons rendered in shared/data/synthetic, so the middle of the two.
  double hip_height_without_crotch = 0.565;
  double min_arm_fraction = 0.65;   // an arm direction must stay inside for this share of an arm's length
  bool Check() const {
    return min_height_px >= 16 && min_symmetry >= 0 && min_symmetry <= 1 && max_lean > 0 && crotch_to_hip >= 0 &&
           crotch_to_hip < 0.2 && min_crotch_height > 0.2 && hip_height_without_crotch > 0.4 &&
           hip_height_without_crotch < 0.7 && min_arm_fraction > 0 && min_arm_fraction <= 1;
  }
};

struct FrameUsability {
  bool usable = false;
  double score = 0;    // 0..1, higher is a better first frame (symmetry, when usable)
  std::string reason;  // why not, when not usable
};

// Whether a silhouette (CV_8U, non-zero = person) shows an upright, roughly symmetric person with the
// whole body in view, the paper's requirement for the first frame.
FrameUsability AssessFirstFrame(const cv::Mat& mask, const FirstFrameOptions& options);

// The 16 joints of the largest blob of `mask`, in image pixels. `facing` says which image side holds
// the subject's left (kFront: image right). Confidence is 1 where the silhouette placed the joint and
// 0.5 where a table proportion did. kNoPerson for an empty or tiny mask.
Expected<Pose2D> LocateFirstFrameJoints(const cv::Mat& mask, Facing facing, const FirstFrameOptions& options);

}  // namespace vid2rig
