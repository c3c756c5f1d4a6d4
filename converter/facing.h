// converter/facing.h — does the subject face the camera or turn their back to it?
//
// Cues, strongest first, all in the head region around the first frame's head and neck joints:
//   1. a frontal face found by OpenCV's Haar cascade (needs a real, unpixelated face);
//   2. the share of skin-coloured pixels (YCrCb box) against dark hair (neutral or warm chroma: not a
//      coloured cap): a face shows skin in the middle of the head, the back of a head shows hair.
// Evidence too weak for either gives kFront with decided = false, and the caller says so.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

#include "converter/pose.h"

namespace vid2rig {

struct FacingOptions {
  bool use_face_detector = true;
  double front_min_skin = 0.30;  // share of the head region's core that is skin, for a face
  double back_max_skin = 0.08;   // at most this much skin...
  double back_min_hair = 0.45;   // ...and at least this much hair, for the back of a head
  bool Check() const {
    return front_min_skin > back_max_skin && back_max_skin >= 0 && front_min_skin <= 1 && back_min_hair > 0 &&
           back_min_hair <= 1;
  }
};

struct FacingEvidence {
  Facing facing = Facing::kFront;
  bool decided = false;
  double score = 0;  // the cue's strength: detector hit = 1, else the skin share of the head core
  std::string cue;   // what decided it, or why nothing did
};

FacingEvidence DetectFacing(const cv::Mat& frame_bgr, const Pose2D& joints, const FacingOptions& options);

// The head region (frame pixels) from the head and neck joints, clipped to the frame; empty if degenerate.
cv::Rect HeadRegion(const Pose2D& joints, const cv::Size& frame_size);

// Skin and hair shares of the central ellipse of a head crop (BGR): the cue used when no face is detected.
struct HeadColours {
  double skin = 0;
  double hair = 0;
};
HeadColours MeasureHeadColours(const cv::Mat& head_bgr);

}  // namespace vid2rig
