#include "converter/hand_colour.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace vid2rig {
namespace {

using body::kParents;

int Bin(const HandColourModel& m, const cv::Vec3b& ycrcb) {
  const int bins = 256 / m.bin_levels;
  return ycrcb[1] / m.bin_levels * bins + ycrcb[2] / m.bin_levels;
}

// Normalised (Cr, Cb) histogram of the pixels of `region` bright enough to have a chroma, blurred by a bin.
cv::Mat Histogram(const HandColourModel& m, const cv::Mat& ycrcb, const cv::Mat& region, double min_luma) {
  const int bins = 256 / m.bin_levels;
  cv::Mat h(bins, bins, CV_32F, cv::Scalar(0));
  int n = 0;
  for (int y = 0; y < ycrcb.rows; ++y) {
    for (int x = 0; x < ycrcb.cols; ++x) {
      const cv::Vec3b& c = ycrcb.at<cv::Vec3b>(y, x);
      if (region.at<uchar>(y, x) == 0 || c[0] < min_luma) continue;
      h.at<float>(c[1] / m.bin_levels, c[2] / m.bin_levels) += 1, ++n;
    }
  }
  if (n > 0) h /= n;
  cv::GaussianBlur(h, h, cv::Size(3, 3), 1.0, 1.0, cv::BORDER_CONSTANT);
  return h;
}

// Hand-coloured pixels of `region` (CV_8U 0/255) in blobs of at least min_blob_share x the hand's area,
// after a 3x3 opening: patches of printed cloth that pass for skin go, a hand stays. `labels`, if given,
// gets each kept pixel's blob label (CV_32S, 0 elsewhere) and `blobs` the label count.
cv::Mat HandMap(const HandColourModel& m, const cv::Mat& ycrcb, const cv::Mat& region, const HandColourOptions& o,
                cv::Mat* labels_out = nullptr, int* blobs = nullptr) {
  cv::Mat hand(ycrcb.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < ycrcb.rows; ++y) {
    for (int x = 0; x < ycrcb.cols; ++x) {
      const cv::Vec3b& c = ycrcb.at<cv::Vec3b>(y, x);
      if (region.at<uchar>(y, x) && c[0] >= o.min_luma && m.is_hand[Bin(m, c)]) hand.at<uchar>(y, x) = 255;
    }
  }
  cv::morphologyEx(hand, hand, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(hand, labels, stats, centroids, 8, CV_32S);
  std::vector<uchar> keep(count, 0);
  for (int label = 1; label < count; ++label) {
    keep[label] = stats.at<int>(label, cv::CC_STAT_AREA) >= o.min_blob_share * m.hand_area_px;
  }
  for (int y = 0; y < hand.rows; ++y) {
    for (int x = 0; x < hand.cols; ++x) {
      int& label = labels.at<int>(y, x);
      if (!keep[label]) label = 0;
      hand.at<uchar>(y, x) = label ? 255 : 0;
    }
  }
  if (labels_out) *labels_out = labels;
  if (blobs) *blobs = count;
  return hand;
}

double Share(const cv::Mat& hand_map, const cv::Mat& region) {
  const int n = cv::countNonZero(region);
  return n ? static_cast<double>(cv::countNonZero(hand_map & region)) / n : 0;
}

// A colour frame and its silhouette, as the cue reads them.
bool InputsFit(const cv::Mat& frame_bgr, const cv::Mat& mask) {
  return !frame_bgr.empty() && frame_bgr.type() == CV_8UC3 && !mask.empty() && mask.type() == CV_8UC1 &&
         mask.size() == frame_bgr.size();
}

}  // namespace

bool HandColourOptions::Check() const {
  return bin_levels >= 1 && bin_levels <= 64 && 256 % bin_levels == 0 && ratio > 0 && min_luma >= 0 &&
         min_luma < 255 && min_hand_share >= 0 && min_hand_share <= 1 && max_body_share >= 0 && max_body_share <= 1 &&
         min_blob_share >= 0;
}

std::optional<HandColourModel> LearnHandColour(const cv::Mat& frame_bgr, const Pose2D& pose, const cv::Mat& mask,
                                               double hand_length_px, const HandColourOptions& options) {
  if (!options.Check() || !InputsFit(frame_bgr, mask) || !(hand_length_px >= 2) ||
      hand_length_px > 0.5 * std::max(frame_bgr.cols, frame_bgr.rows)) {
    return std::nullopt;
  }
  const auto& p = pose.joint_in_image_px;
  for (const cv::Point2f& q : p) {
    if (!(std::abs(q.x) < 1e5f && std::abs(q.y) < 1e5f)) return std::nullopt;  // also NaN
  }
  const int radius = std::max(1, static_cast<int>(std::lround(0.5 * hand_length_px)));
  // The hands: a disc of radius half a hand, centred half a hand past each wrist along the forearm. A
  // hand counts only if its disc meets the silhouette (the area per hand is the blob-size reference).
  cv::Mat hands(mask.size(), CV_8U, cv::Scalar(0));
  int hand_count = 0;
  for (int wrist : {body::kLeftWrist, body::kRightWrist}) {
    const cv::Point2f forearm = p[wrist] - p[kParents[wrist]];
    const float length = std::hypot(forearm.x, forearm.y);
    if (!(length >= 1) || !(length < 1e5f)) continue;  // also NaN
    cv::Mat disc(mask.size(), CV_8U, cv::Scalar(0));
    cv::circle(disc, p[wrist] + forearm * (radius / length), radius, cv::Scalar(255), cv::FILLED);
    disc &= mask;
    if (cv::countNonZero(disc) == 0) continue;
    hands |= disc;
    ++hand_count;
  }
  // The clothes: the trunk (shoulder -> hip on each side and down the middle) and the legs.
  cv::Mat clothes(mask.size(), CV_8U, cv::Scalar(0));
  const cv::Point2f shoulders = 0.5f * (p[body::kLeftShoulder] + p[body::kRightShoulder]);
  const cv::Point2f hips = 0.5f * (p[body::kLeftHip] + p[body::kRightHip]);
  const std::pair<cv::Point2f, cv::Point2f> lines[] = {
      {p[body::kLeftShoulder], p[body::kLeftHip]}, {p[body::kRightShoulder], p[body::kRightHip]}, {shoulders, hips},
      {p[body::kLeftHip], p[body::kLeftKnee]},     {p[body::kLeftKnee], p[body::kLeftAnkle]},
      {p[body::kRightHip], p[body::kRightKnee]},   {p[body::kRightKnee], p[body::kRightAnkle]}};
  for (const auto& [a, b] : lines) cv::line(clothes, a, b, cv::Scalar(255), 2 * radius);
  clothes &= mask & ~hands;
  const int hand_pixels = cv::countNonZero(hands);
  if (hand_count == 0 || hand_pixels == 0 || cv::countNonZero(clothes) == 0) return std::nullopt;

  HandColourModel model;
  model.bin_levels = options.bin_levels;
  model.hand_area_px = static_cast<double>(hand_pixels) / hand_count;
  cv::Mat ycrcb;
  cv::cvtColor(frame_bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  const cv::Mat hand_histogram = Histogram(model, ycrcb, hands, options.min_luma);
  const cv::Mat clothes_histogram = Histogram(model, ycrcb, clothes, options.min_luma);
  model.is_hand.assign(hand_histogram.total(), 0);
  for (int i = 0; i < static_cast<int>(hand_histogram.total()); ++i) {
    const float hand_p = hand_histogram.at<float>(i), clothes_p = clothes_histogram.at<float>(i);
    model.is_hand[i] = hand_p > 0 && hand_p >= options.ratio * clothes_p;
  }
  const cv::Mat hand_map = HandMap(model, ycrcb, mask, options);
  model.hand_share = Share(hand_map, hands);
  model.body_share = Share(hand_map, clothes);
  if (model.hand_share < options.min_hand_share || model.body_share > options.max_body_share) return std::nullopt;
  return model;
}

std::optional<HandTip> FindHandTip(const cv::Mat& frame_bgr, const cv::Mat& mask, const HandColourModel& model,
                                   const HandSearch& search, const HandColourOptions& options) {
  const cv::Point2f elbow = search.elbow_px;
  const float reach = search.reach_px;
  const size_t bins = 256 / std::max(1, options.bin_levels);
  if (!options.Check() || !InputsFit(frame_bgr, mask) || model.bin_levels != options.bin_levels ||
      model.is_hand.size() != bins * bins || !(reach >= 2) || !(reach <= std::max(frame_bgr.cols, frame_bgr.rows)) ||
      !(std::isfinite(elbow.x) && std::isfinite(elbow.y))) {
    return std::nullopt;
  }
  const cv::Rect box = cv::Rect(cvFloor(elbow.x - reach), cvFloor(elbow.y - reach), cvCeil(2 * reach) + 1,
                                cvCeil(2 * reach) + 1) &
                       cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows);
  if (box.area() == 0) return std::nullopt;
  // Searched: the silhouette within reach of the elbow, less the face and neck.
  const cv::Point2f offset = box.tl();
  cv::Mat region(box.size(), CV_8U, cv::Scalar(0));
  cv::circle(region, elbow - offset, cvRound(reach), cv::Scalar(255), cv::FILLED);
  const cv::Point2f head = search.head_px, neck = search.neck_px;
  if (std::isfinite(head.x + head.y + neck.x + neck.y + search.head_radius_px)) {
    const float box_px = static_cast<float>(std::max(box.width, box.height));
    const float width = std::clamp(2.0f * search.head_radius_px, 1.0f, 2.0f * box_px);
    cv::line(region, head - offset, neck - offset, cv::Scalar(0), cvRound(width));
  }
  region &= mask(box);
  cv::Mat ycrcb;
  cv::cvtColor(frame_bgr(box), ycrcb, cv::COLOR_BGR2YCrCb);
  cv::Mat labels;
  int count = 0;
  HandMap(model, ycrcb, region, options, &labels, &count);
  std::vector<float> farthest(count, -1);
  std::vector<cv::Point2f> tips(count);
  std::vector<bool> other_hand(count, false);
  const bool exclude_other =
      std::isfinite(search.other_wrist_px.x + search.other_wrist_px.y) && search.other_hand_radius_px > 0;
  for (int y = 0; y < box.height; ++y) {
    for (int x = 0; x < box.width; ++x) {
      const int label = labels.at<int>(y, x);
      if (label == 0) continue;
      const cv::Point2f q(offset.x + static_cast<float>(x), offset.y + static_cast<float>(y));
      if (exclude_other &&
          std::hypot(q.x - search.other_wrist_px.x, q.y - search.other_wrist_px.y) <= search.other_hand_radius_px) {
        other_hand[label] = true;
      }
      const float d = std::hypot(q.x - elbow.x, q.y - elbow.y);
      if (d > farthest[label]) farthest[label] = d, tips[label] = q;
    }
  }
  // Nearest the prediction (a NaN prediction: the first blob), of the blobs that are not the other hand
  // when there are any: hands held together, or one behind the other in a side view, make one blob.
  const auto nearest = [&](bool allow_other) {
    int chosen = 0;
    float best = 0;
    for (int label = 1; label < count; ++label) {
      if (farthest[label] < 0 || (other_hand[label] && !allow_other)) continue;
      const float d = std::hypot(tips[label].x - search.predicted_px.x, tips[label].y - search.predicted_px.y);
      if (chosen == 0 || d < best) best = d, chosen = label;
    }
    return chosen;
  };
  int chosen = nearest(false);
  if (chosen == 0) chosen = nearest(true);
  if (chosen == 0) return std::nullopt;
  return HandTip{.tip_px = tips[chosen], .shared_with_other_hand = other_hand[chosen]};
}

}  // namespace vid2rig
