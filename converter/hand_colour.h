// converter/hand_colour.h — the hands' colour, learnt on the first frame, as a cue for a wrist that LK has lost.
//
// Why: a hand is low-texture, so LK loses it when it moves fast (a dribble pushes the hand down 10 px a
// frame), and the silhouette's thin-end rule cannot see it when the forearm lies against the body (the
// mask is one blob there). But bare hands, or gloves, usually differ in colour from the clothes: the first
// frame says by how much. Where they do not (a shirtless subject, skin-coloured clothes), the cue is off.
#pragma once

#include <cmath>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "converter/pose.h"

namespace vid2rig {

struct HandColourOptions {
  // The model is a pair of (Cr, Cb) histograms, the hands' and the clothes' (trunk and legs), with bins of
  // bin_levels grey levels, blurred by one bin. A colour is the hands' where the hand histogram is at
  // least `ratio` x the clothes' (Swain & Ballard's ratio back-projection).
  int bin_levels = 8;
  double ratio = 3;
  double min_luma = 40;  // Y level (0-255): darker pixels carry no usable chroma (shadow, hair)
  // The cue is on only if at least min_hand_share of the hands' pixels and at most max_body_share of the
  // clothes' pass: otherwise the clothes would pass for hands.
  double min_hand_share = 0.5;
  double max_body_share = 0.03;
  // A blob must cover this share of the first frame's hand disc to be a hand (specks on printed cloth).
  double min_blob_share = 0.3;
  bool Check() const;
};

// Which (Cr, Cb) bins are the hands', and the hand's area at the first frame.
struct HandColourModel {
  int bin_levels = 8;
  std::vector<unsigned char> is_hand;  // (256 / bin_levels)^2 bins, Cr major
  double hand_area_px = 0;             // pixel count of the silhouette in a hand disc, per hand
  double hand_share = 0, body_share = 0;  // of the first frame's hand and clothes pixels that pass
};

// Learns the model from the first frame (CV_8UC3 BGR), its joints (image pixels) and silhouette (CV_8UC1).
// hand_length_px: wrist -> fingertip in the image. nullopt when the hands are hidden, too small, or not
// distinct from the clothes, or on bad input.
std::optional<HandColourModel> LearnHandColour(const cv::Mat& frame_bgr, const Pose2D& pose, const cv::Mat& mask,
                                               double hand_length_px, const HandColourOptions& options);

// Where to look for one hand, in image pixels.
struct HandSearch {
  cv::Point2f elbow_px;  // searched within reach_px of it
  float reach_px = 0;
  // The face and neck are skin too: closer than head_radius_px to the segment head_px -> neck_px is not
  // searched. A NaN head: no exclusion.
  cv::Point2f head_px{NAN, NAN}, neck_px{NAN, NAN};
  float head_radius_px = 0;
  cv::Point2f predicted_px{NAN, NAN};  // of several blobs, the one whose tip is nearest this (NaN: the first)
  // The other wrist, where it is known: a blob that comes within other_hand_radius_px of it is the other
  // hand's, and is taken only when there is no other (HandTip::shared_with_other_hand). NaN or a radius
  // <= 0: none.
  cv::Point2f other_wrist_px{NAN, NAN};
  float other_hand_radius_px = 0;
};

struct HandTip {
  cv::Point2f tip_px;  // image pixels
  // The blob also comes within other_hand_radius_px of the other wrist, and no other blob was found: the
  // hands are together (or one is behind the other in a side view), or this hand is hidden and the blob is
  // the other one. Weaker evidence, so the tracker lets it move the wrist but not pull the elbow after it.
  bool shared_with_other_hand = false;
};

// The tip of the hand-coloured blob reachable from the elbow: the blob pixel farthest from
// `search.elbow_px`, within `search.reach_px`, inside the silhouette and away from the face and neck. Of
// several blobs, the one whose tip is nearest `search.predicted_px`, preferring blobs that are not the
// other hand's. Crossed bare forearms make one blob, whose far end may be the other hand. nullopt if no
// blob is big enough, or on bad input (frame not CV_8UC3, mask not CV_8UC1 of its size, a model not made
// with these options).
std::optional<HandTip> FindHandTip(const cv::Mat& frame_bgr, const cv::Mat& mask, const HandColourModel& model,
                                   const HandSearch& search, const HandColourOptions& options);

}  // namespace vid2rig
