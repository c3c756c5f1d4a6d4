#include "converter/tracker.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "converter/segmentation.h"
#include "skeleton/anthropometry.h"

namespace vid2rig {
namespace {

using body::kParents;
constexpr int kJoints = body::kJointCount;

float Length(cv::Point2f v) { return std::hypot(v.x, v.y); }

// Extremities and the joint the limb direction is measured from.
struct Extremity { int joint, parent; };
constexpr Extremity kExtremities[] = {{body::kHead, body::kNeck},
                                      {body::kLeftWrist, body::kLeftElbow},
                                      {body::kRightWrist, body::kRightElbow},
                                      {body::kLeftAnkle, body::kLeftKnee},
                                      {body::kRightAnkle, body::kRightKnee}};

// Bones between tracked joints, parents before children.
constexpr int kLimitedBones[] = {body::kHead,      body::kLeftElbow,  body::kLeftWrist, body::kRightElbow,
                                 body::kRightWrist, body::kLeftKnee,  body::kLeftAnkle, body::kRightKnee,
                                 body::kRightAnkle};

bool IsLimitedBone(int joint) {
  return std::find(std::begin(kLimitedBones), std::end(kLimitedBones), joint) != std::end(kLimitedBones);
}

// The point nearest q that is within ra of a and within rb of b: q itself, its projection onto one disc
// when that lies in the other, or else the nearer of the two points where the circles cross. Used to move
// a middle joint (elbow, knee) so that both of its bones keep their bounds at once. Where the discs do not
// meet, b (a child too far for both bones, likely slid) gives way and a's bound is kept: keeping b's
// instead, as a single clamp would, measured CMU 05_12 3.80 -> 4.23 %.
// Where the circles about a (radius ra) and b (rb) cross, the crossing on the side of the a -> b line that
// `side` points to from a (either one for a side along the line); the point of the line nearest both when
// they do not meet. Needs a != b.
cv::Point2f CircleCrossing(cv::Point2f a, float ra, cv::Point2f b, float rb, cv::Point2f side) {
  const float d = Length(b - a);
  const cv::Point2f u = (b - a) * (1 / d), n(-u.y, u.x);
  const float x = (d * d + ra * ra - rb * rb) / (2 * d), h = std::sqrt(std::max(0.0f, ra * ra - x * x));
  return a + u * x + (n.dot(side) >= 0 ? n : -n) * h;
}

cv::Point2f NearestInBothDiscs(cv::Point2f q, cv::Point2f a, float ra, cv::Point2f b, float rb) {
  const auto within = [](cv::Point2f x, cv::Point2f centre, float r) {
    return Length(x - centre) <= r * 1.0001f + 1e-3f;
  };
  const auto project = [](cv::Point2f x, cv::Point2f centre, float r) {
    const float d = Length(x - centre);
    return d <= r || d < 1e-6f ? x : centre + (x - centre) * (r / d);
  };
  if (within(q, a, ra) && within(q, b, rb)) return q;
  const cv::Point2f on_a = project(q, a, ra), on_b = project(q, b, rb);
  if (within(on_a, b, rb)) return on_a;
  if (within(on_b, a, ra)) return on_b;
  // The discs do not meet (coincident centres return above): keep a's bound, on its circle toward b.
  const float d = Length(b - a);
  if (d >= ra + rb) return a + (b - a) * (ra / d);
  return CircleCrossing(a, ra, b, rb, q - a);  // the crossing on q's side is the nearer
}

// Zero-mean normalised cross-correlation of two equal-size CV_8U patches; `texture` gets the smaller std.
double Ncc(const cv::Mat& a, const cv::Mat& b, double* texture) {
  cv::Scalar mean_a, std_a, mean_b, std_b;
  cv::meanStdDev(a, mean_a, std_a);
  cv::meanStdDev(b, mean_b, std_b);
  *texture = std::min(std_a[0], std_b[0]);
  if (*texture < 1e-6) return 0;
  cv::Mat fa, fb;
  a.convertTo(fa, CV_64F, 1, -mean_a[0]);
  b.convertTo(fb, CV_64F, 1, -mean_b[0]);
  return fa.dot(fb) / (a.total() * std_a[0] * std_b[0]);
}

bool InsideImage(cv::Point2f p, const cv::Size& size) {
  return p.x >= 0 && p.y >= 0 && p.x <= size.width - 1 && p.y <= size.height - 1;
}

}  // namespace

bool TrackerOptions::Check() const {
  return window_px >= 5 && window_px % 2 == 1 && pyramid_levels >= 0 && max_iterations > 0 && epsilon > 0 &&
         max_forward_backward_px > 0 && max_forward_backward_doubtful_px >= 0 && doubtful_confidence_factor >= 0 &&
         doubtful_confidence_factor <= 1 && normalise_sigma_px >= 0 && normalise_std_floor > 0 &&
         reacquire_ncc <= 1 && search_radius_px >= 0 && lost_velocity_decay >= 0 && lost_velocity_decay <= 1 &&
         lost_confidence_factor >= 0 && lost_confidence_factor <= 1 && mask_search_px >= 0 && bone_slack >= 0 &&
         growth_window_frames >= 0 && growth_deadband >= 0 && growth_deadband < 1 && feet_band >= 0 &&
         feet_band < 1 && feet_ground >= 0 && feet_ground <= 1 && feet_min_area >= 0 && feet_min_area <= 1 &&
         feet_tie_min_confidence >= 0 && feet_tie_min_confidence <= 1 && feet_knee_tie_min_px >= 0 &&
         extremity_slack >= 0 && extremity_slack < 1 && extremity_fan_deg >= 0 &&
         extremity_min_limb >= 0 &&
         arm_upper_arm_cone_deg >= 0 && arm_upper_arm_cone_deg < 180 && min_below_head >= 0 && min_below_head < 1 &&
         (max_below_head == 0 || max_below_head > 1) &&
         other_hand_radius >= 0 && knee_min_rise >= 0 && knee_min_rise < 1 && knee_max_off_leg >= 0 &&
         thigh_max_width >= 0 && thigh_max_width < 1 && turned_torso_ratio >= 0 && turned_torso_ratio <= 1 &&
         side_on_torso_ratio >= 0 && side_on_torso_ratio < 1 &&
         (turned_torso_ratio == 0 || turned_torso_ratio > side_on_torso_ratio) && min_travel_per_frame > 0 &&
         travel_window_frames >= 1 &&
         hand_colour_options.Check();
}

namespace {

// The neck, shoulders and hips move nearly as one rigid plate in the image from one frame to the next.
constexpr double kMinRigidSpread = 0.1;       // x figure height: the reference joints' extent
constexpr double kMaxRigidScaleChange = 0.1;  // per frame
constexpr double kMaxRigidTurnRad = 0.17;     // per frame (about 10 degrees)
// Two plates, since the waist bends (a crouch moves the hips toward the shoulders): shoulders and neck, and
// the two hips.
constexpr std::array<std::array<int, 3>, 2> kTorsoPlates = {{{body::kNeck, body::kLeftShoulder, body::kRightShoulder},
                                                             {body::kLeftHip, body::kRightHip, -1}}};

// Of two ankles on one foot, the one that followed the other leg there, or -1 if nothing says which. The
// one lost more recently came onto this foot by losing its own. A tie (both lost in the same frame, this one
// or an earlier one, and tracked alike since; or neither lost since the start; walk-across loses both for 20
// frames at a time): the one whose confidence is under half the other's, if the other's is at least
// `min_confidence`. Confidence halves with each lost frame and regains 0.2 with each tracked one, so the
// lower has mostly been lost longer or more recently; two near 0 say nothing (CMU 06_01: moving the lower
// of two near 1e-5 took the wrong foot). Restricted to both lost this frame, Xia neutral_01 lost its gain
// (2.60 -> 2.84 %). Where confidence says nothing either, the knees: the ankle to move is the one whose
// knee is over the empty foot's shin, the other's over the occupied one (the pairing with the smaller sum
// of x offsets from the shins' middles), if the pairings differ by over `knee_tie_min_px`. Dribble's
// crossed feet leave both ankles lost at 0 confidence on one foot (frames 111-112), their knees on their
// own legs. Lost knees count: the knee rules keep them on their own legs, and counting only tracked knees
// took every gain away (dribble, CMU 06_01).
int AnkleThatFollowedTheOtherLeg(const int (&ankles)[2], const std::array<int, body::kJointCount>& frames_since_lost,
                                 const Pose2D& pose, double min_confidence, float empty_shin_x_px,
                                 float occupied_shin_x_px, double knee_tie_min_px) {
  const int since[2] = {frames_since_lost[ankles[0]], frames_since_lost[ankles[1]]};
  if (since[0] != since[1]) return since[0] < since[1] ? ankles[0] : ankles[1];
  const float c[2] = {pose.confidence[ankles[0]], pose.confidence[ankles[1]]};
  const int surer = c[0] >= c[1] ? 0 : 1;
  if (c[surer] >= min_confidence && c[surer] > 2 * c[1 - surer]) return ankles[1 - surer];
  const float knee_x_px[2] = {pose.joint_in_image_px[kParents[ankles[0]]].x, pose.joint_in_image_px[kParents[ankles[1]]].x};
  // The pairings' summed offsets: ankle 0 moved (its knee over the empty shin), or ankle 1.
  const float offset_px[2] = {std::abs(knee_x_px[0] - empty_shin_x_px) + std::abs(knee_x_px[1] - occupied_shin_x_px),
                              std::abs(knee_x_px[1] - empty_shin_x_px) + std::abs(knee_x_px[0] - occupied_shin_x_px)};
  if (std::abs(offset_px[0] - offset_px[1]) <= knee_tie_min_px) return -1;
  return offset_px[0] < offset_px[1] ? ankles[0] : ankles[1];
}

// The similarity (rotation, scale, translation) that best maps `from` onto `to` (least squares, >= 2 points).
bool FitSimilarity(const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& to, cv::Matx23f* map) {
  if (from.size() < 2) return false;
  cv::Point2f mean_from(0, 0), mean_to(0, 0);
  for (size_t i = 0; i < from.size(); ++i) mean_from += from[i], mean_to += to[i];
  mean_from *= 1.0f / from.size(), mean_to *= 1.0f / to.size();
  double a = 0, b = 0, norm = 0;  // to - mean_to = [a -b; b a] (from - mean_from)
  for (size_t i = 0; i < from.size(); ++i) {
    const cv::Point2f p = from[i] - mean_from, q = to[i] - mean_to;
    a += p.x * q.x + p.y * q.y;
    b += p.x * q.y - p.y * q.x;
    norm += p.x * p.x + p.y * p.y;
  }
  if (norm < 1e-6) return false;
  a /= norm, b /= norm;
  const float fa = static_cast<float>(a), fb = static_cast<float>(b);
  *map = cv::Matx23f(fa, -fb, mean_to.x - (fa * mean_from.x - fb * mean_from.y),
                     fb, fa, mean_to.y - (fb * mean_from.x + fa * mean_from.y));
  return true;
}

}  // namespace

void DeriveTorsoJoints(Pose2D* pose) {
  namespace a = anthropometry;
  auto& p = pose->joint_in_image_px;
  auto& c = pose->confidence;
  const cv::Point2f shoulders = (p[body::kLeftShoulder] + p[body::kRightShoulder]) * 0.5f;
  const cv::Point2f hips = (p[body::kLeftHip] + p[body::kRightHip]) * 0.5f;
  const auto at = [&](double height) {
    const float t = static_cast<float>((a::kShoulder - height) / (a::kShoulder - a::kHip));
    return shoulders + (hips - shoulders) * t;
  };
  p[body::kChest] = at(a::kChest);
  p[body::kAbdomen] = at(a::kAbdomen);
  const float confidence = std::min({c[body::kLeftShoulder], c[body::kRightShoulder], c[body::kLeftHip], c[body::kRightHip]});
  c[body::kChest] = c[body::kAbdomen] = confidence;
}

float RayExit(const cv::Mat& mask, cv::Point2f from_px, cv::Point2f unit, float max_px) {
  const auto inside = [&](cv::Point2f p) {
    const int x = cvRound(p.x), y = cvRound(p.y);
    return x >= 0 && y >= 0 && x < mask.cols && y < mask.rows && mask.at<uchar>(y, x) != 0;
  };
  if (mask.empty() || !inside(from_px)) return -1;
  float last_inside = 0;
  int outside_run = 0;
  for (float t = 1; t <= max_px; t += 1) {
    if (inside(from_px + unit * t)) {
      last_inside = t;
      outside_run = 0;
    } else if (++outside_run >= 3) {
      return last_inside;
    }
  }
  return -1;
}

JointTracker::JointTracker(const TrackerOptions& options, const std::array<float, kJoints>& image_bone_max_px,
                           double figure_height_px)
    : options_(options), start_bone_max_px_(image_bone_max_px), image_bone_max_px_(image_bone_max_px) {
  namespace a = anthropometry;
  // The figure's height in pixels from the limb bounds, for the end lengths (joint -> silhouette tip).
  double sum = 0;
  int count = 0;
  const std::pair<int, double> limbs[] = {{body::kLeftElbow, a::kUpperArm}, {body::kRightElbow, a::kUpperArm},
                                          {body::kLeftWrist, a::kForearm},  {body::kRightWrist, a::kForearm},
                                          {body::kLeftKnee, a::kThigh},     {body::kRightKnee, a::kThigh},
                                          {body::kLeftAnkle, a::kShank},    {body::kRightAnkle, a::kShank}};
  for (const auto& [joint, fraction] : limbs) {
    if (image_bone_max_px[joint] > 0) sum += image_bone_max_px[joint] / fraction, ++count;
  }
  const double height_px = figure_height_px > 0 ? figure_height_px : count ? sum / count : 0;
  figure_height_px_ = height_px;
  // Along the limb: the ray down the shank leaves the foot at the sole whichever way the foot points.
  end_length_px_[body::kHead] = static_cast<float>((a::kHeadTop - a::kHeadCentre) * height_px);
  end_length_px_[body::kLeftWrist] = end_length_px_[body::kRightWrist] = static_cast<float>(a::kHand * height_px);
  end_length_px_[body::kLeftAnkle] = end_length_px_[body::kRightAnkle] = static_cast<float>(a::kAnkle * height_px);
  start_end_length_px_ = end_length_px_;
  start_figure_height_px_ = figure_height_px_;
}

namespace {

float TorsoPx(const Pose2D& pose) {
  const auto& p = pose.joint_in_image_px;
  return Length(p[body::kNeck] - 0.5f * (p[body::kLeftHip] + p[body::kRightHip]));
}

// The mask run on row y that holds x0 ([first, last] x), if (x0, y) is on the mask.
std::optional<std::pair<int, int>> MaskRunThrough(const cv::Mat& mask, int y, int x0) {
  for (const auto& run : MaskRowRuns(mask, y)) {
    if (run.first <= x0 && x0 <= run.second) return run;
  }
  return std::nullopt;
}

// The torso's silhouette width in pixels: the narrowest of the mask runs through the shoulder-centre ->
// hip-centre line at 0.25, 0.35 and 0.45 of the way down (below where a shrug or a raised arm widens the
// shoulders' row, above the hanging hands), and that run's middle x; 0 if the line is off the mask there.
float TorsoWidthPx(const cv::Mat& mask, const Pose2D& pose, float* middle_x_px = nullptr) {
  if (mask.empty()) return 0;
  const auto& p = pose.joint_in_image_px;
  const cv::Point2f top = 0.5f * (p[body::kLeftShoulder] + p[body::kRightShoulder]);
  const cv::Point2f bottom = 0.5f * (p[body::kLeftHip] + p[body::kRightHip]);
  float narrowest_px = 0;
  for (float f : {0.25f, 0.35f, 0.45f}) {
    const cv::Point2f q = top + f * (bottom - top);
    const auto run = MaskRunThrough(mask, cvRound(q.y), cvRound(q.x));
    if (!run) continue;
    const float width_px = static_cast<float>(run->second - run->first + 1);
    if (narrowest_px == 0 || width_px < narrowest_px) {
      narrowest_px = width_px;
      if (middle_x_px) *middle_x_px = 0.5f * static_cast<float>(run->first + run->second);
    }
  }
  return narrowest_px;
}

}  // namespace

void JointTracker::FollowGrowth(const Pose2D& pose, const cv::Rect& silhouette) {
  if (options_.growth_window_frames <= 0 || start_torso_px_ <= 0 || start_silhouette_px_ <= 0 ||
      silhouette.empty()) {
    return;
  }
  const auto median_of_window = [&](std::vector<float>* ratios, float ratio) {
    ratios->push_back(ratio);
    if (ratios->size() > static_cast<size_t>(options_.growth_window_frames)) ratios->erase(ratios->begin());
    std::vector<float> sorted = *ratios;
    const size_t lower_middle = (sorted.size() - 1) / 2;  // an even window takes the lower of the two
    std::nth_element(sorted.begin(), sorted.begin() + lower_middle, sorted.end());
    return sorted[lower_middle];
  };
  const float torso = median_of_window(&torso_over_start_, TorsoPx(pose) / start_torso_px_);
  const float height =
      median_of_window(&silhouette_over_start_, static_cast<float>(silhouette.height) / start_silhouette_px_);
  growth_ = std::max(1.0f, std::min(torso, height) - static_cast<float>(options_.growth_deadband));
  for (int j = 0; j < kJoints; ++j) {
    image_bone_max_px_[j] = start_bone_max_px_[j] * growth_;
    end_length_px_[j] = start_end_length_px_[j] * growth_;
  }
  figure_height_px_ = start_figure_height_px_ * growth_;
}

cv::Mat JointTracker::Prepare(const cv::Mat& gray) const {
  cv::Mat g;
  if (gray.channels() == 3) {
    cv::cvtColor(gray, g, cv::COLOR_BGR2GRAY);
  } else {
    g = gray;
  }
  if (g.depth() != CV_8U) g.convertTo(g, CV_8U);
  if (options_.normalise_sigma_px <= 0) return g;
  // (I - local mean) / local std: a brightness gain or offset over the neighbourhood cancels out.
  cv::Mat f, mean, mean_sq;
  g.convertTo(f, CV_32F);
  cv::GaussianBlur(f, mean, cv::Size(), options_.normalise_sigma_px);
  cv::GaussianBlur(f.mul(f), mean_sq, cv::Size(), options_.normalise_sigma_px);
  cv::Mat variance = cv::max(mean_sq - mean.mul(mean), 0) + options_.normalise_std_floor * options_.normalise_std_floor;
  cv::Mat std_dev;
  cv::sqrt(variance, std_dev);
  cv::Mat normalised = (f - mean) / std_dev;
  cv::Mat out;
  normalised.convertTo(out, CV_8U, 32, 128);
  return out;
}

std::vector<cv::Mat> JointTracker::Pyramid(const cv::Mat& image) const {
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(image, pyramid, cv::Size(options_.window_px, options_.window_px),
                              options_.pyramid_levels, true);
  return pyramid;
}

void JointTracker::StoreTemplates(const cv::Mat& image, const Pose2D& pose, bool all) {
  const cv::Size window(options_.window_px, options_.window_px);
  for (int j : body::kTrackedJoints) {
    if (all || !lost_[j]) cv::getRectSubPix(image, window, pose.joint_in_image_px[j], template_[j]);
  }
}

void JointTracker::Start(const cv::Mat& gray, const Pose2D& pose, const cv::Mat& mask, const cv::Mat& frame_bgr) {
  // Back to the start's bounds first: the hand colour below is sized by them.
  image_bone_max_px_ = start_bone_max_px_;
  end_length_px_ = start_end_length_px_;
  figure_height_px_ = start_figure_height_px_;
  growth_ = 1;
  start_torso_px_ = TorsoPx(pose);
  start_silhouette_px_ = mask.empty() ? 0.0f : static_cast<float>(cv::boundingRect(mask).height);
  torso_over_start_.clear();
  silhouette_over_start_.clear();
  hand_colour_.reset();
  if (options_.hand_colour) {
    hand_colour_ = LearnHandColour(frame_bgr, pose, mask, end_length_px_[body::kLeftWrist], options_.hand_colour_options);
  }
  previous_image_ = Prepare(gray);
  previous_pyramid_ = Pyramid(previous_image_);
  previous_pose_ = pose;
  for (int j = 0; j < kJoints; ++j) start_confidence_[j] = std::max(pose.confidence[j], 0.5f);
  for (int j = 0; j < kJoints; ++j) start_from_head_px_[j] = pose.joint_in_image_px[j] - pose.joint_in_image_px[body::kHead];
  // The head anchors the shoulders only if it was placed with confidence and sits a plausible height above
  // them (a head placed on the background would pin the shoulders to a wrong point every frame).
  const float neck_below_px = start_from_head_px_[body::kNeck].y;
  head_anchors_ = pose.confidence[body::kHead] >= 0.5f && neck_below_px > 0 &&
                  (image_bone_max_px_[body::kHead] <= 0 || neck_below_px <= 2 * image_bone_max_px_[body::kHead]);
  velocity_px_.fill(cv::Point2f(0, 0));
  hip_x_from_thigh_axis_px_.fill(std::nullopt);
  const auto& q = pose.joint_in_image_px;
  start_torso_width_px_ = TorsoWidthPx(mask, pose);
  side_on_ = false;
  head_x_history_px_.clear();
  for (int j = 1; j < kJoints; ++j) start_bone_px_[j] = Length(q[j] - q[kParents[j]]);
  start_left_from_middle_px_ = {0.5f * (q[body::kLeftShoulder].x - q[body::kRightShoulder].x),
                                0.5f * (q[body::kLeftHip].x - q[body::kRightHip].x)};
  start_neck_from_middle_px_ = q[body::kNeck].x - 0.5f * (q[body::kLeftShoulder].x + q[body::kRightShoulder].x);
  lost_.fill(false);
  frames_since_lost_.fill(0);
  StoreTemplates(previous_image_, pose, true);
}

bool JointTracker::Reacquire(int joint, const cv::Mat& image, cv::Point2f centre, cv::Point2f* found) const {
  const cv::Mat& patch = template_[joint];
  if (patch.empty()) return false;
  cv::Scalar mean, std_dev;
  cv::meanStdDev(patch, mean, std_dev);
  if (std_dev[0] < options_.min_texture_std) return false;
  const int half = options_.window_px / 2, r = options_.search_radius_px;
  const cv::Rect roi = cv::Rect(cvRound(centre.x) - r - half, cvRound(centre.y) - r - half, 2 * (r + half) + 1,
                                2 * (r + half) + 1) &
                       cv::Rect(0, 0, image.cols, image.rows);
  if (roi.width <= patch.cols || roi.height <= patch.rows) return false;
  cv::Mat score;
  cv::matchTemplate(image(roi), patch, score, cv::TM_CCOEFF_NORMED);
  double best;
  cv::Point at;
  cv::minMaxLoc(score, nullptr, &best, nullptr, &at);
  if (best < options_.reacquire_ncc) return false;
  // Sub-pixel peak by a parabola through the neighbours on each axis.
  const auto refine = [&](int x, int y, int dx, int dy) {
    if (x - dx < 0 || y - dy < 0 || x + dx >= score.cols || y + dy >= score.rows) return 0.0;
    const double l = score.at<float>(y - dy, x - dx), c = score.at<float>(y, x), h = score.at<float>(y + dy, x + dx);
    const double denominator = l - 2 * c + h;
    return std::abs(denominator) < 1e-9 ? 0.0 : std::clamp(0.5 * (l - h) / denominator, -0.5, 0.5);
  };
  *found = cv::Point2f(static_cast<float>(roi.x + at.x + half + refine(at.x, at.y, 1, 0)),
                       static_cast<float>(roi.y + at.y + half + refine(at.x, at.y, 0, 1)));
  return true;
}

void JointTracker::ApplyBoneLimits(Pose2D* pose) {
  auto& p = pose->joint_in_image_px;
  for (int pass = 0; pass < 2; ++pass) {
    for (int child : kLimitedBones) {
      const int parent = kParents[child];
      const float limit = BoneLimitPx(child);
      const cv::Point2f bone = p[child] - p[parent];
      const float length = Length(bone);
      if (limit <= 0 || length <= limit) continue;
      // Move the end that is less trustworthy: the child, except that a lost parent moves when the child
      // was tracked (a lost neck included: the head is the best-tracked joint, and must not be pulled down
      // after it) or is a wrist the hand colour put on its own hand within the arm's reach of the shoulder
      // (an arm swung up with both joints lost leaves the elbow behind; jump 2.05 -> 1.72 %).
      const bool colour_wrist =
          options_.colour_wrist_pulls_elbow && own_hand_by_colour_[child] && WithinArmReach(*pose, child);
      const bool move_parent = lost_[parent] && (!lost_[child] || colour_wrist);
      const float parent_limit = IsLimitedBone(parent) ? BoneLimitPx(parent) : 0;
      if (move_parent && parent_limit > 0) {
        // An elbow or knee: onto both its bounds at once, or the next bone's clamp would undo this one.
        p[parent] = NearestInBothDiscs(p[parent], p[kParents[parent]], parent_limit, p[child], limit);
      } else {
        const int mover = move_parent ? parent : child;
        const cv::Point2f fixed = move_parent ? p[child] : p[parent];
        p[mover] = fixed + (p[mover] - fixed) * (limit / length);
      }
      pose->confidence[move_parent ? parent : child] *= options_.corrected_confidence_factor;
    }
  }
}

void JointTracker::ApplyExtremities(const cv::Mat& mask, Pose2D* pose) {
  if (mask.empty()) return;
  auto& p = pose->joint_in_image_px;
  for (const Extremity& e : kExtremities) {
    const float end = end_length_px_[e.joint];
    const cv::Point2f limb = p[e.joint] - p[e.parent];
    const float limb_px = Length(limb);
    // A limb (or the head over the neck) much shorter than its bound points at the camera: its image
    // direction is noise, and the silhouette's end is not along it (dribble's tracked wrist over its elbow
    // was thrown 50-65 px onto the shirt). A lost one is still re-seeded: byebye's waving hand needs it
    // (p95 2.5 -> 5.8 % without, measured in a variant since dropped).
    const bool points_at_camera = limb_px < options_.extremity_min_limb * image_bone_max_px_[e.joint];
    if (end <= 0 || limb_px < 1 || placed_by_colour_[e.joint] || (!lost_[e.joint] && points_at_camera)) continue;
    const cv::Point2f unit = limb / limb_px;
    const float slack = static_cast<float>(options_.extremity_slack), tol = static_cast<float>(options_.extremity_tolerance_px);
    const float longest = end * (1 + slack) + tol;
    const float search = longest + end * static_cast<float>(options_.extremity_max_drift) + tol;
    // The central ray must leave the mask (else the end is hidden against the body); the fan's farthest
    // exit is the end, so that a limb direction a little off does not leave through the side of the hand.
    const float centre_exit = RayExit(mask, p[e.joint], unit, search);
    if (centre_exit < 0) continue;
    float exit = centre_exit;
    for (double deg : {-1.0, -0.5, 0.5, 1.0}) {
      const double a = deg * options_.extremity_fan_deg * M_PI / 180;
      const cv::Point2f r(static_cast<float>(unit.x * std::cos(a) - unit.y * std::sin(a)),
                          static_cast<float>(unit.x * std::sin(a) + unit.y * std::cos(a)));
      exit = std::max(exit, RayExit(mask, p[e.joint], r, search) * static_cast<float>(std::cos(a)));
    }
    const float shortest = std::max(0.0f, end * (1 - slack) - tol);
    float target = std::clamp(exit, shortest, longest);
    if (lost_[e.joint]) target = end;  // re-seeded from the silhouette: the nominal end length
    if (std::abs(exit - target) < 1e-3f) continue;
    // Only drift is corrected on a tracked joint: a far end usually belongs to another body part.
    if (!lost_[e.joint] && exit - longest > options_.extremity_max_drift * end) continue;
    p[e.joint] += unit * (exit - target);
    pose->confidence[e.joint] *= options_.corrected_confidence_factor;
  }
}

namespace {

// Mask pixels on the line through `centre` across `unit`, counted outward both ways until the first gap.
int WidthAcross(const cv::Mat& mask, cv::Point2f centre, cv::Point2f unit, int max_half_px) {
  const cv::Point2f across(-unit.y, unit.x);
  int width = 0;
  for (float side : {1.0f, -1.0f}) {
    for (int t = side > 0 ? 0 : 1; t <= max_half_px; ++t) {
      const cv::Point2f q = centre + across * (side * static_cast<float>(t));
      const int x = cvRound(q.x), y = cvRound(q.y);
      if (x < 0 || y < 0 || x >= mask.cols || y >= mask.rows || mask.at<uchar>(y, x) == 0) break;
      ++width;
    }
  }
  return width;
}

}  // namespace

void JointTracker::ApplyArmEnds(const cv::Mat& mask, Pose2D* pose) {
  if (mask.empty() || figure_height_px_ <= 0 || options_.arm_ray_step_deg <= 0) return;
  auto& p = pose->joint_in_image_px;
  const float hand = end_length_px_[body::kLeftWrist];
  const int max_width = static_cast<int>(options_.arm_end_width * figure_height_px_);
  for (int wrist : {body::kLeftWrist, body::kRightWrist}) {
    const int elbow = kParents[wrist];
    const float forearm = image_bone_max_px_[wrist];
    // A wrist the hand colour placed this frame is left alone: the colour is the more specific cue.
    if (forearm <= 0 || hand <= 0 || placed_by_colour_[wrist]) continue;
    const float reach = ArmReachPx(wrist);
    const float max_exit = static_cast<float>(options_.arm_max_reach) * reach;
    // Thin ends of the mask within the arm's reach, one per run of neighbouring ray directions: the ray of
    // the run that reaches farthest points along the forearm (its neighbours leave through the side).
    std::vector<cv::Point2f> ends;
    float run_best = -1;
    cv::Point2f run_end;
    const auto close_run = [&] {
      if (run_best > 0) ends.push_back(run_end);
      run_best = -1;
    };
    const int steps = static_cast<int>(std::round(360 / options_.arm_ray_step_deg));
    int first_run_end = -1;
    // The upper arm is a thin end too, seen from the elbow: rays near it are not the hand.
    const cv::Point2f to_shoulder = p[kParents[elbow]] - p[elbow];
    const float upper_px = Length(to_shoulder);
    const float upper_cos = static_cast<float>(std::cos(options_.arm_upper_arm_cone_deg * M_PI / 180));
    for (int k = 0; k < steps; ++k) {
      const double a = k * options_.arm_ray_step_deg * M_PI / 180;
      const cv::Point2f unit(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)));
      // Searched a little past the reach, so that an end right at it is seen leaving the mask.
      const float exit = RayExit(mask, p[elbow], unit, max_exit + options_.extremity_tolerance_px + 3);
      const bool along_upper_arm = upper_px > 1 && unit.dot(to_shoulder) > upper_cos * upper_px;
      const bool thin = !along_upper_arm && exit >= options_.arm_min_reach * reach && exit <= max_exit + options_.extremity_tolerance_px &&
                        WidthAcross(mask, p[elbow] + unit * std::max(1.0f, exit - hand), unit, max_width) <= max_width;
      if (thin) {
        if (exit > run_best) run_best = exit, run_end = p[elbow] + unit * std::max(0.0f, exit - hand);
      } else {
        // The upper arm's cone ends a run but says nothing about the mask (a bad one is thin everywhere).
        if (first_run_end < 0 && !along_upper_arm) first_run_end = k;
        close_run();
      }
    }
    close_run();
    if (ends.empty() || first_run_end < 0) continue;  // no end, or every direction thin (a bad mask)
    float best = 1e30f;
    cv::Point2f nearest;
    for (const cv::Point2f& e : ends) {
      if (Length(e - p[wrist]) < best) best = Length(e - p[wrist]), nearest = e;
    }
    if (best <= options_.arm_end_snap * hand) continue;
    p[wrist] = nearest;
    pose->confidence[wrist] *= options_.corrected_confidence_factor;
  }
}

void JointTracker::ApplyFeet(const cv::Mat& mask, const cv::Rect& extent, Pose2D* pose) {
  if (!options_.two_feet || mask.empty() || figure_height_px_ <= 0) return;
  auto& p = pose->joint_in_image_px;
  const int ankles[2] = {body::kLeftAnkle, body::kRightAnkle};
  const float hip_y = 0.5f * (p[body::kLeftHip].y + p[body::kRightHip].y);
  const float sole_y = static_cast<float>(extent.br().y - 1);
  // Only a body on its feet: the sole half a leg below the hips, and the ankles below them.
  const float leg_px = image_bone_max_px_[body::kLeftKnee] + image_bone_max_px_[body::kLeftAnkle];
  if (sole_y - hip_y < 0.5f * leg_px || p[ankles[0]].y < hip_y || p[ankles[1]].y < hip_y) return;
  const int top = std::max(extent.y, static_cast<int>(hip_y + options_.feet_band * (sole_y - hip_y)));
  if (top >= extent.br().y - 2) return;
  const cv::Rect band(extent.x, top, extent.width, extent.br().y - top);
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(mask(band), labels, stats, centroids, 8, CV_32S);
  // The blobs that reach down near the sole (label 0 is the background): exactly two feet, of like size
  // (Pose2Sim cam01's mask has a cable by the standing foot, a fifth of its area).
  const auto bottom_row = [&](int label) {  // band-local
    return stats.at<int>(label, cv::CC_STAT_TOP) + stats.at<int>(label, cv::CC_STAT_HEIGHT) - 1;
  };
  std::vector<int> blobs;
  for (int label = 1; label < count; ++label) {
    if (sole_y - static_cast<float>(band.y + bottom_row(label)) <= options_.feet_ground * figure_height_px_) {
      blobs.push_back(label);
    }
  }
  std::sort(blobs.begin(), blobs.end(), [&](int a, int b) {
    return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
  });
  if (blobs.size() != 2 ||
      stats.at<int>(blobs[1], cv::CC_STAT_AREA) < options_.feet_min_area * stats.at<int>(blobs[0], cv::CC_STAT_AREA)) {
    return;
  }
  // Which blob each ankle is on: the one it is in (by label: the boxes of crossed legs overlap), else the
  // nearer by bounding box.
  const auto blob_of = [&](cv::Point2f q) {
    const cv::Point at(cvRound(q.x) - band.x, cvRound(q.y) - band.y);
    if (at.x >= 0 && at.y >= 0 && at.x < labels.cols && at.y < labels.rows) {
      const int label = labels.at<int>(at);
      for (int i = 0; i < 2; ++i) {
        if (label == blobs[i]) return i;
      }
    }
    float best = 1e30f;
    int which = -1;
    for (int i = 0; i < 2; ++i) {
      const cv::Rect box(band.x + stats.at<int>(blobs[i], cv::CC_STAT_LEFT),
                         band.y + stats.at<int>(blobs[i], cv::CC_STAT_TOP),
                         stats.at<int>(blobs[i], cv::CC_STAT_WIDTH), stats.at<int>(blobs[i], cv::CC_STAT_HEIGHT));
      const float dx = std::max({static_cast<float>(box.x) - q.x, 0.0f, q.x - static_cast<float>(box.br().x - 1)});
      const float dy = std::max({static_cast<float>(box.y) - q.y, 0.0f, q.y - static_cast<float>(box.br().y - 1)});
      const float d = std::hypot(dx, dy);
      if (d < best) best = d, which = i;
    }
    return which;
  };
  const int on[2] = {blob_of(p[ankles[0]]), blob_of(p[ankles[1]])};
  if (on[0] != on[1]) return;
  const int empty = blobs[1 - on[0]], row = bottom_row(empty);
  // The middle of a blob's pixels on one band-local row; false if it has none there.
  const auto middle_x_of = [&](int label, int r, float* x_px) {
    if (r < 0 || r >= labels.rows) return false;
    int sum_x = 0, n = 0;
    for (int x = 0; x < labels.cols; ++x) {
      if (labels.at<int>(r, x) == label) sum_x += x, ++n;
    }
    if (n > 0) *x_px = static_cast<float>(band.x) + static_cast<float>(sum_x) / static_cast<float>(n);
    return n > 0;
  };
  const auto middle_x = [&](int r, float* x_px) { return middle_x_of(empty, r, x_px); };
  float empty_shin_x_px = 0, occupied_shin_x_px = 0;  // on each blob's top row, which it has
  middle_x_of(empty, stats.at<int>(empty, cv::CC_STAT_TOP), &empty_shin_x_px);
  middle_x_of(blobs[on[0]], stats.at<int>(blobs[on[0]], cv::CC_STAT_TOP), &occupied_shin_x_px);
  const int ankle = AnkleThatFollowedTheOtherLeg(ankles, frames_since_lost_, *pose, options_.feet_tie_min_confidence,
                                                 empty_shin_x_px, occupied_shin_x_px, options_.feet_knee_tie_min_px);
  if (ankle < 0) return;
  // An ankle's height above the sole, on the shin's axis: the line through the blob's middles two and three
  // ankle heights up (the lower shin, above the foot), extrapolated down to it. Seen from the side the foot
  // reaches ahead of the ankle, so the middle of the sole (the eighth session's rule) put it 36-43 px ahead in
  // walk-across, and LK kept that offset through each stance; one row's middle, with the shin inclined, was
  // 15 px off in a frontal walk (Xia old_13). Without those rows, the middle of the sole.
  const float ankle_up_px = end_length_px_[ankle];
  const int lower_up = cvRound(2 * ankle_up_px), upper_up = cvRound(3 * ankle_up_px);  // rows above the sole
  float x_px, lower_shin_x_px, upper_shin_x_px;
  if (upper_up > lower_up && middle_x(row - lower_up, &lower_shin_x_px) && middle_x(row - upper_up, &upper_shin_x_px)) {
    x_px = lower_shin_x_px + (lower_shin_x_px - upper_shin_x_px) * (static_cast<float>(lower_up) - ankle_up_px) /
                                 static_cast<float>(upper_up - lower_up);
  } else if (!middle_x(row, &x_px)) {
    return;
  }
  p[ankle] = cv::Point2f(x_px, static_cast<float>(band.y + row) - ankle_up_px);
  velocity_px_[ankle] = cv::Point2f(0, 0);
  pose->confidence[ankle] *= options_.corrected_confidence_factor;
  lost_[ankle] = false;  // placed: the bone rule moves its (lost) knee to it, not it back to the knee
}

bool JointTracker::WithinArmReach(const Pose2D& pose, int wrist) const {
  const int elbow = kParents[wrist], shoulder = kParents[elbow];
  const float reach = BoneLimitPx(elbow) + BoneLimitPx(wrist);
  return Length(pose.joint_in_image_px[wrist] - pose.joint_in_image_px[shoulder]) <= reach;
}

float JointTracker::BoneLimitPx(int child) const {
  return image_bone_max_px_[child] * static_cast<float>(1 + options_.bone_slack);
}

float JointTracker::ArmReachPx(int wrist) const {
  return image_bone_max_px_[wrist] + end_length_px_[wrist];
}

void JointTracker::ApplyHandColour(const cv::Mat& frame_bgr, const cv::Mat& mask, Pose2D* pose) {
  placed_by_colour_.fill(false);
  own_hand_by_colour_.fill(false);
  if (!hand_colour_ || frame_bgr.empty() || mask.empty()) return;
  auto& p = pose->joint_in_image_px;
  const float hand = end_length_px_[body::kLeftWrist];
  // The face and neck are skin too: not searched within a head's radius (head centre -> top, with a margin)
  // of the head -> neck line.
  const float head_radius = 1.25f * end_length_px_[body::kHead];
  for (int wrist : {body::kLeftWrist, body::kRightWrist}) {
    if (!lost_[wrist]) continue;
    const int elbow = kParents[wrist];
    const int other = wrist == body::kLeftWrist ? body::kRightWrist : body::kLeftWrist;
    HandSearch search{.elbow_px = p[elbow],
                      .reach_px = static_cast<float>(options_.arm_max_reach) * ArmReachPx(wrist),
                      .head_px = p[body::kHead],
                      .neck_px = p[body::kNeck],
                      .head_radius_px = head_radius,
                      .predicted_px = p[wrist]};
    // Where the other wrist is known: tracked (it may have slid; the arm-end rule runs later), or placed
    // on its own hand just before. A lost one that is not placed yet excludes nothing.
    if (!lost_[other] || own_hand_by_colour_[other]) {
      search.other_wrist_px = p[other];
      search.other_hand_radius_px = static_cast<float>(options_.other_hand_radius) * hand;
    }
    const std::optional<HandTip> found =
        FindHandTip(frame_bgr, mask, *hand_colour_, search, options_.hand_colour_options);
    if (!found) continue;
    const cv::Point2f tip = found->tip_px;
    // The wrist is a hand's length back from the tip toward the elbow (half the way, for a forearm that
    // points at the camera and shows as little more than the hand).
    const cv::Point2f to_tip = tip - p[elbow];
    const float d = Length(to_tip);
    p[wrist] = d < 1 ? tip : tip - to_tip * (std::min(hand, 0.5f * d) / d);
    pose->confidence[wrist] *= options_.corrected_confidence_factor;
    placed_by_colour_[wrist] = true;
    own_hand_by_colour_[wrist] = !found->shared_with_other_hand;
  }
  // Both placed, the second on the first's blob (the first one searched could not know): neither is its own.
  const bool both = placed_by_colour_[body::kLeftWrist] && placed_by_colour_[body::kRightWrist];
  if (both && !(own_hand_by_colour_[body::kLeftWrist] && own_hand_by_colour_[body::kRightWrist])) {
    own_hand_by_colour_[body::kLeftWrist] = own_hand_by_colour_[body::kRightWrist] = false;
  }
}

// LK on a shoulder sees mostly the upper arm, so an arm raised overhead drags the shoulder up with it, and
// the torso plates and the hips follow (jump: shoulders 25 px above the head). The head is the best-tracked
// joint (hair and face have texture), and the neck and shoulders hang below it by nearly a constant amount:
// a bowed head shortens it to about 2/3 (dribble, jump truth).
void JointTracker::KeepShouldersBelowTheHead(Pose2D* pose) {
  if (options_.min_below_head <= 0 || !head_anchors_ || lost_[body::kHead]) return;
  auto& p = pose->joint_in_image_px;
  for (int j : {body::kNeck, body::kLeftShoulder, body::kRightShoulder}) {
    const float start_below_px = start_from_head_px_[j].y;
    if (start_below_px <= 0 || p[j].y - p[body::kHead].y >= options_.min_below_head * growth_ * start_below_px) continue;
    p[j] = p[body::kHead] + start_from_head_px_[j] * growth_;
    velocity_px_[j] = p[j] - previous_pose_.joint_in_image_px[j];
    pose->confidence[j] *= options_.corrected_confidence_factor;
    lost_[j] = false;  // placed, so the plates can lean on it
  }
}

// The other way, LK on a shoulder follows an arm that swings down over it (jump's landing: the forearms fold
// up in front of the shoulders, which were dragged 30-50 px down). No pose of an upright body puts the neck
// or a shoulder much farther below the head than at the start: a head tilted away from a shoulder or a
// sideways lean adds at most a third (jump's truth peaks at 1.29 x, CMU 06_01's at 1.38 x as it comes
// toward the camera, which the growth covers). So one lower than max_below_head x its start height below
// the head (x the growth) is raised to it, y only. After the parents are followed: a lost elbow that went
// down with its shoulder is where the arm went, and raising it too would undo that. But two lost hips
// followed the mean shift of these tracked joints (FollowTorsoPlates), dragged part and all, so they are
// raised by the mean of the raises (jump's landing: the hips sank 20-30 px with the shoulders).
void JointTracker::CapShouldersBelowTheHead(Pose2D* pose) {
  if (options_.max_below_head <= 0 || !head_anchors_ || lost_[body::kHead]) return;
  auto& p = pose->joint_in_image_px;
  float raised_sum_px = 0;
  int tracked = 0;
  for (int j : {body::kNeck, body::kLeftShoulder, body::kRightShoulder}) {
    const float start_below_px = start_from_head_px_[j].y;
    const float lowest_allowed_y_px =
        p[body::kHead].y + static_cast<float>(options_.max_below_head) * growth_ * start_below_px;
    const float raise_px = start_below_px > 0 ? std::max(0.0f, p[j].y - lowest_allowed_y_px) : 0.0f;
    if (!lost_[j]) raised_sum_px += raise_px, ++tracked;
    if (raise_px <= 0) continue;
    p[j].y -= raise_px;
    // The velocity is left as tracked: restarting it from the capped point measured worse (jump 1.38 ->
    // 1.41 %), since the next frame's LK starts from the capped point anyway.
    pose->confidence[j] *= options_.corrected_confidence_factor;
  }
  if (options_.rigid_torso && tracked > 0 && raised_sum_px > 0 && lost_[body::kLeftHip] && lost_[body::kRightHip]) {
    for (int hip : {body::kLeftHip, body::kRightHip}) p[hip].y -= raised_sum_px / static_cast<float>(tracked);
  }
}

// The two hip -> ankle line knee rules below read a leg as hanging when hip -> ankle is within 60 degrees
// of straight down in the image (its y over its length above this).
constexpr float kMinHangCos = 0.5f;

// A lost knee well off the line from its hip to its (tracked or placed) ankle has followed the other leg:
// seen from the side the legs cross at every step, and walk-across ran with both knees on one leg for half
// its strides, 40-60 px off. The true knee is near that line in the image: within 0.17 of its shank's image
// length on the four frontal shared clips, and within 0.49 (median 0.21) seen from the side, where the
// walk bends it sideways. So it is moved sideways onto the line at its height (after the raise above
// ankles, so at its final one). Putting it on the line at the thigh's share of thigh + shank gained
// walk-across more (PA-MPJPE -17.6 mm against -10.0, both at a 0.3 threshold; its knees also sit 20-27 px
// low) but put a crouching knee, its thigh foreshortened toward the camera, too low. Moving every lost knee
// onto the line cost walk-perspective 1.01 -> 1.06 % and dribble's protocol 4.62 -> 5.32 %. The hip may be
// lost too (walk-across's right hip is, in 125 of 133 frames): the plates keep it near its place. The
// confidence is left to the loss's own decay (x 0.5 a frame), and the velocity to FollowParents.
void JointTracker::KeepLostKneesOnTheirLegs(Pose2D* pose) {
  if (options_.knee_max_off_leg <= 0) return;
  auto& p = pose->joint_in_image_px;
  for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
    const int knee = kParents[ankle], hip = kParents[knee];
    const float shank_max_px = image_bone_max_px_[ankle];
    const cv::Point2f hip_to_ankle_px = p[ankle] - p[hip], hip_to_knee_px = p[knee] - p[hip];
    const float leg_px = Length(hip_to_ankle_px);
    if (!lost_[knee] || lost_[ankle] || hip_to_ankle_px.y <= kMinHangCos * leg_px || shank_max_px <= 0) continue;
    const float off_leg_px =
        std::abs(hip_to_knee_px.x * hip_to_ankle_px.y - hip_to_knee_px.y * hip_to_ankle_px.x) / leg_px;
    if (off_leg_px < static_cast<float>(options_.knee_max_off_leg) * shank_max_px) continue;
    p[knee].x = p[hip].x + hip_to_ankle_px.x * hip_to_knee_px.y / hip_to_ankle_px.y;
  }
}

// A knee bends forward: flexion swings the shank back, so the knee sits in front of the hip -> ankle line.
// Seen side-on the bend is in the image plane; seen from the front it is in depth and the knee stays on
// the line (the rule above). So once the torso band shows the body side-on (NarrowTurnedTorso) and the
// head has travelled sideways at least min_travel_per_frame x the figure height a frame over the last
// travel_window_frames (people walk forward, as the lift's travel cost assumes), a lost knee over a
// tracked or placed ankle, the leg hanging, goes where the start's thigh and shank image lengths (x the
// growth) meet, on the side it travels to (the other side when tracking backward in time); on the line at
// the thigh's share when the leg is at least thigh + shank long. It replaces what the two rules above did.
// walk-across's lost knees followed their hips while the legs swung, 25-33 px off in its side-on frames.
void JointTracker::KeepLostKneesInFront(Pose2D* pose) {
  auto& p = pose->joint_in_image_px;
  const size_t window = static_cast<size_t>(options_.travel_window_frames);
  head_x_history_px_.push_back(p[body::kHead].x);
  if (head_x_history_px_.size() > window + 1) head_x_history_px_.erase(head_x_history_px_.begin());
  if (!options_.side_on_knees_forward || !side_on_ || head_x_history_px_.size() <= window ||
      figure_height_px_ <= 0) {
    return;
  }
  const float travel_px = head_x_history_px_.back() - head_x_history_px_.front();
  if (travel_px == 0 ||
      std::abs(travel_px) < options_.min_travel_per_frame * static_cast<double>(window) * figure_height_px_) {
    return;
  }
  const float forward = (travel_px > 0) != options_.backward_in_time ? 1.0f : -1.0f;
  for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
    const int knee = kParents[ankle], hip = kParents[knee];
    if (!lost_[knee] || lost_[ankle]) continue;
    const float thigh_px = start_bone_px_[knee] * growth_, shank_px = start_bone_px_[ankle] * growth_;
    const cv::Point2f hip_to_ankle_px = p[ankle] - p[hip];
    const float leg_px = Length(hip_to_ankle_px);
    // A leg across the image (a kick, lying down) has no front side to tell by x.
    if (leg_px < 1 || hip_to_ankle_px.y <= kMinHangCos * leg_px || thigh_px <= 0 || shank_px <= 0) continue;
    // A placement, not motion: the velocity is left, as NarrowTurnedTorso does (adding the move to the
    // knee's velocity measured PA-MPJPE 0.5 mm apart on walk-across, a run of its own).
    p[knee] = leg_px >= thigh_px + shank_px
                  ? p[hip] + hip_to_ankle_px * (thigh_px / (thigh_px + shank_px))
                  : CircleCrossing(p[hip], thigh_px, p[ankle], shank_px, cv::Point2f(forward, 0));
    pose->confidence[knee] *= options_.corrected_confidence_factor;
  }
}

// A lost knee moves with its lost hip (limb_follows_parent), so when the hips drop into a crouch it can sink
// below its tracked ankle (jump's landing: 90 px off). In an upright body the knee is above the ankle, so a
// lost one is raised to knee_min_rise x the shank's bound above it (before the bone and silhouette rules,
// which may still move it); tracked knees are left alone (a kick or a kneel may put a knee that low).
void JointTracker::KeepKneesAboveAnkles(Pose2D* pose) {
  if (options_.knee_min_rise <= 0) return;
  auto& p = pose->joint_in_image_px;
  for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
    const int knee = kParents[ankle], hip = kParents[knee];
    const float lowest_knee_y_px =
        p[ankle].y - static_cast<float>(options_.knee_min_rise) * image_bone_max_px_[ankle];
    const bool upright = p[ankle].y > p[hip].y;  // not in a handstand or lying down
    if (!lost_[knee] || lost_[ankle] || !upright || image_bone_max_px_[ankle] <= 0 || p[knee].y <= lowest_knee_y_px) {
      continue;
    }
    p[knee].y = lowest_knee_y_px;
    pose->confidence[knee] *= options_.corrected_confidence_factor;
  }
}

namespace {

// The x at `hip`'s height of the thigh's axis: the line through the middles of the silhouette's horizontal
// runs at four heights between the knee and the hip (the crotch and the knee's bulge left out), fitted by
// least squares. A run is used only if it is one thigh: no wider than max_width_px and not also holding
// the other leg's hip -> knee line (the legs side by side). Needs two runs.
std::optional<float> ThighAxisXAtHip(const cv::Mat& mask, cv::Point2f hip, cv::Point2f knee, cv::Point2f other_hip,
                                     cv::Point2f other_knee, int max_width_px) {
  double sy = 0, sx = 0, syy = 0, sxy = 0;
  int n = 0;
  for (float f : {0.2f, 0.35f, 0.5f, 0.65f}) {  // from the knee up
    const int y = cvRound(knee.y + f * (hip.y - knee.y)), x0 = cvRound(knee.x + f * (hip.x - knee.x));
    const auto run = MaskRunThrough(mask, y, x0);
    if (!run || run->second - run->first + 1 > max_width_px) continue;
    const int left = run->first, right = run->second;
    if (std::abs(other_knee.y - other_hip.y) > 1) {
      const float u = (static_cast<float>(y) - other_hip.y) / (other_knee.y - other_hip.y);
      const float other_x = other_hip.x + u * (other_knee.x - other_hip.x);
      if (other_x >= static_cast<float>(left - 2) && other_x <= static_cast<float>(right + 2)) continue;
    }
    const double middle = 0.5 * (left + right);
    sy += y, sx += middle, syy += static_cast<double>(y) * y, sxy += y * middle, ++n;
  }
  const double det = n * syy - sy * sy;
  if (n < 2 || std::abs(det) < 1e-6) return std::nullopt;
  const double slope = (n * sxy - sy * sx) / det, intercept = (sx - slope * sy) / n;
  return static_cast<float>(intercept + slope * hip.y);
}

}  // namespace

// Both hips are often lost on plain trousers (jump: 54 of 63 frames), and then follow the shoulders, which
// say nothing of where the legs went: jump's hips close from 82 to 27 px apart while the shoulders keep
// their width, and the lost hips stayed 20 px outside the thighs. The thighs' silhouette does show it. A
// hip's offset from its thigh's axis is learnt while the hip is tracked (so a rig whose hip joint sits off
// the axis keeps its own), and a lost hip is put back at that offset, x only. Only while both thighs are
// read, below tracked knees: a walk's crossing legs hide one thigh behind the other, and a single reading
// then takes the wrong leg (walk-perspective: 1.01 -> 1.21 % without this condition).
void JointTracker::KeepLostHipsOnThighs(const cv::Mat& mask, Pose2D* pose) {
  if (options_.thigh_max_width <= 0 || mask.empty() || figure_height_px_ <= 0) return;
  auto& p = pose->joint_in_image_px;
  const int max_width_px = static_cast<int>(options_.thigh_max_width * figure_height_px_);
  constexpr int kKnees[2] = {body::kLeftKnee, body::kRightKnee};
  std::array<std::optional<float>, 2> axis_x;
  for (int side : {0, 1}) {
    const int knee = kKnees[side], hip = kParents[knee], other_knee = kKnees[1 - side];
    // A leg that does not hang below its hip (sitting, a kick) has no vertical thigh to read.
    if (lost_[knee] || p[knee].y - p[hip].y < 0.5f * image_bone_max_px_[knee]) continue;
    axis_x[side] = ThighAxisXAtHip(mask, p[hip], p[knee], p[kParents[other_knee]], p[other_knee], max_width_px);
  }
  if (!axis_x[0] || !axis_x[1]) return;
  for (int side : {0, 1}) {
    const int hip = kParents[kKnees[side]];
    if (!lost_[hip]) {
      hip_x_from_thigh_axis_px_[side] = p[hip].x - *axis_x[side];
    } else if (hip_x_from_thigh_axis_px_[side]) {
      p[hip].x = *axis_x[side] + *hip_x_from_thigh_axis_px_[side];
      pose->confidence[hip] *= options_.corrected_confidence_factor;
    }
  }
}

// A torso turning side-on narrows in the image: its shoulders and hips close toward its centre line.
// Tracked, LK follows that; but on plain cloth the neck, shoulders and hips are lost, and the plates carry
// them at their frontal width (walk-across turns from facing the camera to walking across it in frames
// 12-30: its lost shoulders stayed 40 px apart, the truth's 0-12, and the lost neck and hips sat 15-30 px
// off). The silhouette shows the turn. With the torso's cross-section an ellipse, frontal width W and
// side-on width k W, its image width at yaw a is W sqrt(cos^2 a + k^2 sin^2 a): the ratio r of the band's
// width now to its start's (x the growth) gives cos a. Only below turned_torso_ratio, a turn past about
// 70 degrees: arms against the torso's sides and then away from them, a lean or a crouch narrow the band
// with no turn (its least ratio on the frontal benchmark clips is 0.64-0.67 on CMU 05_12, jump and Pose2Sim
// cam03, 0.70 and up on the rest; walk-across side-on is 0.40-0.47). Then a lost shoulder or hip goes to
// its tracked partner's x plus the start offset between them x cos a, and a lost pair about the band's
// middle (their own mean measured worse: walk-across 1.58 against 1.39 %, the near shoulder, tracked
// longest, had drifted forward); the hips about that middle too, a simplification (a side-on torso
// leaning forward has its hips behind its chest); a lost neck goes to the shoulders' middle plus its start
// offset x cos a. x only: the turn does not move them up or down. It runs after the first silhouette
// pull, so that a lost joint left behind off the mask does not miss the band; the joints it moves are
// inside the band, and only the last pull checks them again. KeepLostHipsOnThighs, later, has the last
// word on a lost hip when both knees are tracked. Limits: the growth is never below 1, so a figure
// walking away to 1.8 x its start distance would read as turned; one k for every body and costume; and a
// clip that starts side-on never reads as turned.
void JointTracker::NarrowTurnedTorso(const cv::Mat& mask, Pose2D* pose) {
  side_on_ = false;
  if (options_.turned_torso_ratio <= 0 || start_torso_width_px_ <= 0) return;
  float band_middle_x_px = 0;
  const float width_px = TorsoWidthPx(mask, *pose, &band_middle_x_px);
  if (width_px <= 0) return;
  const double r = width_px / (start_torso_width_px_ * growth_), k = options_.side_on_torso_ratio;
  if (r >= options_.turned_torso_ratio) return;
  side_on_ = true;
  const float cos_yaw = static_cast<float>(std::sqrt(std::max(0.0, (r * r - k * k) / (1 - k * k))));
  auto& p = pose->joint_in_image_px;
  // A placement, not motion: the velocity is left as it was. Adding the move to it would let a joint coast
  // on when the rule stops firing (the band near the threshold, an arm swung out) and push lost elbows the
  // other way through FollowParents (measured with the knee rule below: walk-across's 2D the same,
  // PA-MPJPE 0.4 mm apart).
  const auto move_x = [&](int j, float x_px) {
    p[j].x = x_px;
    pose->confidence[j] *= options_.corrected_confidence_factor;
  };
  constexpr int kPairs[2][2] = {{body::kLeftShoulder, body::kRightShoulder}, {body::kLeftHip, body::kRightHip}};
  for (int i : {0, 1}) {
    const int left = kPairs[i][0], right = kPairs[i][1];
    const float left_from_middle_px = start_left_from_middle_px_[i] * growth_ * cos_yaw;
    if (lost_[left] && lost_[right]) {
      move_x(left, band_middle_x_px + left_from_middle_px);
      move_x(right, band_middle_x_px - left_from_middle_px);
    } else if (lost_[left]) {
      move_x(left, p[right].x + 2 * left_from_middle_px);
    } else if (lost_[right]) {
      move_x(right, p[left].x - 2 * left_from_middle_px);
    }
  }
  if (lost_[body::kNeck]) {
    move_x(body::kNeck, 0.5f * (p[body::kLeftShoulder].x + p[body::kRightShoulder].x) +
                            start_neck_from_middle_px_ * growth_ * cos_yaw);
  }
}

// A lost torso joint moves with the torso joints that were tracked, not by its own constant velocity: on
// plain clothing the neck and hips are often lost for long stretches while the shoulders hold, and a
// velocity guess drifts off (dribble's neck: 40 px over 100 frames).
void JointTracker::FollowTorsoPlates(Pose2D* pose) {
  auto& p = pose->joint_in_image_px;
  for (const auto& plate : kTorsoPlates) {
    for (int j : plate) {
      if (j < 0 || !lost_[j]) continue;
      std::vector<cv::Point2f> from, to;
      for (int k : plate) {
        if (k < 0 || k == j || lost_[k]) continue;
        from.push_back(previous_pose_.joint_in_image_px[k]);
        to.push_back(p[k]);
      }
      const cv::Point2f previous = previous_pose_.joint_in_image_px[j];
      if (from.size() < 2) {
        // One partner (the other hip): move with it. None: with the mean shift of the other plate's tracked
        // joints (jump often loses both hips).
        if (from.empty()) {
          for (const auto& other : kTorsoPlates) {
            for (int k : other) {
              if (&other == &plate || k < 0 || lost_[k]) continue;
              from.push_back(previous_pose_.joint_in_image_px[k]);
              to.push_back(p[k]);
            }
          }
          if (from.empty()) continue;
        }
        cv::Point2f shift(0, 0);
        for (size_t i = 0; i < from.size(); ++i) shift += to[i] - from[i];
        velocity_px_[j] = shift * (1.0f / from.size());
        p[j] = previous + velocity_px_[j];
        continue;
      }
      cv::Matx23f map;
      if (!FitSimilarity(from, to, &map)) continue;
      // Only a well-spread reference gives a trustworthy turn (a side view stacks the shoulders), and a
      // torso does not turn or scale much in one frame.
      const cv::Rect2f extent = cv::boundingRect(from);
      const double spread = std::max(extent.width, extent.height);
      const double scale = std::hypot(map(0, 0), map(1, 0)), turn = std::atan2(map(1, 0), map(0, 0));
      if (spread < kMinRigidSpread * figure_height_px_ || std::abs(scale - 1) > kMaxRigidScaleChange ||
          std::abs(turn) > kMaxRigidTurnRad) {
        continue;
      }
      const cv::Point2f moved(map(0, 0) * previous.x + map(0, 1) * previous.y + map(0, 2),
                              map(1, 0) * previous.x + map(1, 1) * previous.y + map(1, 2));
      velocity_px_[j] = moved - previous;
      p[j] = moved;
    }
  }
}

// A lost head, elbow, knee or ankle moves with its parent, plus its own motion relative to the parent
// decayed as a lost joint's velocity is: the parent carries the body's motion (a walk, a jump), which a
// decaying velocity of the joint alone loses (walk-perspective's lost head stayed put while the body came
// toward the camera, and ended 90 px low, under the neck). Parents come first, so a chain follows its root.
// Not the wrists: a waving hand's relative motion overshoots (byebye's right wrist 4.6 -> 5.7 %), and the
// hand-colour and arm-end rules re-seed them anyway.
void JointTracker::FollowParents(const std::array<cv::Point2f, body::kJointCount>& velocity_before,
                                 Pose2D* pose) {
  for (int j : {body::kHead, body::kLeftElbow, body::kRightElbow, body::kLeftKnee, body::kLeftAnkle,
                body::kRightKnee, body::kRightAnkle}) {
    if (!lost_[j]) continue;
    const int parent = body::kParents[j];
    // The head only with a tracked neck: a lost neck is itself a guess (the plates'). On the benchmark clips
    // this condition changes nothing measurable; Pose2Sim cam01 loses 6.0 -> 7.8 % to the head's following
    // a tracked but wrong neck either way (docs/depth-and-tracking.md).
    if (j == body::kHead && lost_[parent]) continue;
    const cv::Point2f parent_shift = pose->joint_in_image_px[parent] - previous_pose_.joint_in_image_px[parent];
    const cv::Point2f relative = (velocity_before[j] - velocity_before[parent]) *
                                 static_cast<float>(options_.lost_velocity_decay);
    velocity_px_[j] = parent_shift + relative;
    pose->joint_in_image_px[j] = previous_pose_.joint_in_image_px[j] + velocity_px_[j];
  }
}

Pose2D JointTracker::Track(const cv::Mat& gray, const cv::Mat& mask, const cv::Mat& frame_bgr) {
  // Every rule of this frame sees one scale: the torso as last tracked, the silhouette as it is now.
  const cv::Rect silhouette = mask.empty() ? cv::Rect() : cv::boundingRect(mask);
  FollowGrowth(previous_pose_, silhouette);
  const cv::Mat image = Prepare(gray);
  std::vector<cv::Mat> pyramid = Pyramid(image);
  std::vector<cv::Point2f> from, forward, backward;
  for (int j : body::kTrackedJoints) from.push_back(previous_pose_.joint_in_image_px[j]);
  std::vector<uchar> status_forward, status_backward;
  std::vector<float> error;
  const cv::Size window(options_.window_px, options_.window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.max_iterations,
                                  options_.epsilon);
  cv::calcOpticalFlowPyrLK(previous_pyramid_, pyramid, from, forward, status_forward, error, window,
                           options_.pyramid_levels, criteria, 0, options_.min_eigen_threshold);
  cv::calcOpticalFlowPyrLK(pyramid, previous_pyramid_, forward, backward, status_backward, error, window,
                           options_.pyramid_levels, criteria, 0, options_.min_eigen_threshold);

  Pose2D pose = previous_pose_;
  const auto velocity_before = velocity_px_;
  for (size_t i = 0; i < body::kTrackedJoints.size(); ++i) {
    const int j = body::kTrackedJoints[i];
    const bool flowed = status_forward[i] && status_backward[i] && InsideImage(forward[i], image.size());
    const float round_trip_px = Length(backward[i] - from[i]);
    bool ok = flowed && round_trip_px <= options_.max_forward_backward_px;
    // A round trip that misses by a few pixels still beats a constant-velocity guess on low-texture cloth.
    bool doubtful = flowed && !ok && round_trip_px <= options_.max_forward_backward_doubtful_px;
    if ((ok || doubtful) && !template_[j].empty()) {
      // Appearance: an occluder slides over a joint without moving it, which LK alone reports as success.
      cv::Mat patch;
      cv::getRectSubPix(image, window, forward[i], patch);
      double texture;
      const double ncc = Ncc(patch, template_[j], &texture);
      const bool looks_right = texture < options_.min_texture_std || ncc >= options_.min_appearance_ncc;
      ok = ok && looks_right;
      doubtful = doubtful && looks_right;
    }
    const bool was_lost = lost_[j];
    const cv::Point2f previous = previous_pose_.joint_in_image_px[j];
    float& confidence = pose.confidence[j];
    cv::Point2f found;
    if (!ok && !doubtful) velocity_px_[j] *= static_cast<float>(options_.lost_velocity_decay);
    const cv::Point2f centre = ok || doubtful ? forward[i] : previous + velocity_px_[j];
    // A joint lost or doubtful is searched by its last good appearance: this re-acquires it exactly after an
    // occlusion instead of keeping the offset of the prediction.
    if ((was_lost || !ok) && Reacquire(j, image, centre, &found)) {
      pose.joint_in_image_px[j] = found;
      velocity_px_[j] = found - previous;
      confidence = previous_pose_.confidence[j] * (was_lost ? 1.0f : options_.reacquired_confidence_factor);
      lost_[j] = false;
    } else if (ok) {
      velocity_px_[j] = forward[i] - previous;
      pose.joint_in_image_px[j] = forward[i];
      // Just back from a loss without matching its old appearance: tracked, but not yet trusted more.
      confidence = was_lost ? previous_pose_.confidence[j]
                            : std::min(start_confidence_[j], previous_pose_.confidence[j] + options_.confidence_gain);
      lost_[j] = false;
    } else if (doubtful) {
      velocity_px_[j] = forward[i] - previous;
      pose.joint_in_image_px[j] = forward[i];
      confidence = previous_pose_.confidence[j] * options_.doubtful_confidence_factor;
      lost_[j] = false;
    } else {
      pose.joint_in_image_px[j] = centre;  // constant-velocity prediction; the silhouette rules follow
      confidence = previous_pose_.confidence[j] * options_.lost_confidence_factor;
      lost_[j] = true;
    }
  }
  for (int j : body::kTrackedJoints) frames_since_lost_[j] = lost_[j] ? 0 : frames_since_lost_[j] + 1;
  KeepShouldersBelowTheHead(&pose);
  if (options_.rigid_torso) FollowTorsoPlates(&pose);
  if (options_.limb_follows_parent) FollowParents(velocity_before, &pose);
  CapShouldersBelowTheHead(&pose);
  // Silhouette first (the limb-end rays start inside it), then the limb ends, then the bone bounds, and the
  // silhouette again for a joint the bone rule pulled out of it (e.g. into the gap of a bent elbow).
  const auto pull_inside = [&] {
    for (int j : body::kTrackedJoints) {
      if (PullInside(mask, options_.mask_search_px, &pose.joint_in_image_px[j])) {
        pose.confidence[j] *= options_.corrected_confidence_factor;
      }
    }
  };
  pull_inside();
  NarrowTurnedTorso(mask, &pose);  // after the pull: a lost torso joint left behind off the mask misses the band
  ApplyHandColour(frame_bgr, mask, &pose);  // first: the arm-end, extremity and bone rules read its flags
  ApplyArmEnds(mask, &pose);
  ApplyFeet(mask, silhouette, &pose);
  ApplyExtremities(mask, &pose);
  KeepKneesAboveAnkles(&pose);
  KeepLostKneesOnTheirLegs(&pose);  // after the raise: the line's x at the knee's final height
  KeepLostKneesInFront(&pose);
  KeepLostHipsOnThighs(mask, &pose);
  ApplyBoneLimits(&pose);
  pull_inside();
  DeriveTorsoJoints(&pose);
  StoreTemplates(image, pose, false);
  previous_image_ = image;
  previous_pyramid_ = std::move(pyramid);
  previous_pose_ = pose;
  return pose;
}

}  // namespace vid2rig
