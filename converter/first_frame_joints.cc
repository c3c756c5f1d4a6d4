#include "converter/first_frame_joints.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <opencv2/imgproc.hpp>

#include "converter/segmentation.h"
#include "skeleton/anthropometry.h"

namespace vid2rig {
namespace {
namespace a = anthropometry;

using Run = std::pair<int, int>;       // [first, last] x of a horizontal run of foreground pixels
constexpr double kArmRadius = 0.035;  // x H, half an upper arm's thickness

bool Inside(const cv::Mat& mask, cv::Point2d p) {
  const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
  return x >= 0 && y >= 0 && x < mask.cols && y < mask.rows && mask.at<uint8_t>(y, x) != 0;
}

// Distance along `direction` from `origin` at which the silhouette is left for good (gaps of up to
// `max_gap` samples are bridged), searched up to `max_distance`.
double ExitDistance(const cv::Mat& mask, cv::Point2d origin, cv::Point2d direction, double max_distance, int max_gap) {
  double last_inside = 0;
  int gap = 0;
  for (double r = 0; r <= max_distance; r += 1) {
    if (Inside(mask, origin + r * direction)) {
      last_inside = r;
      gap = 0;
    } else if (++gap > max_gap) {
      break;
    }
  }
  return last_inside;
}

// The silhouette's frame: vertical extent, height, and the centre line.
struct Frame {
  int top = 0, floor = 0;  // first and last row of the person
  double height = 0;       // H in pixels
  double centre_x = 0;
  double YAt(double height_fraction) const { return floor - height_fraction * height; }  // above the floor
};

// Centre line from the head (the top 0.13 H, the most symmetric part of an upright body) and the torso
// run at chest height, which arms and legs do not move.
double CentreLine(const cv::Mat& mask, const Frame& f) {
  double sum = 0, count = 0;
  const int head_bottom = static_cast<int>(f.YAt(a::kChin));
  for (int y = f.top; y <= head_bottom; ++y) {
    for (const Run& run : MaskRowRuns(mask, y)) {
      sum += (run.first + run.second) * 0.5 * (run.second - run.first + 1);
      count += run.second - run.first + 1;
    }
  }
  const double head_x = count > 0 ? sum / count : mask.cols / 2.0;
  // The torso run at chest height is the one containing the head's x.
  for (const Run& run : MaskRowRuns(mask, static_cast<int>(f.YAt(a::kChest)))) {
    if (run.first <= head_x && head_x <= run.second && (run.second - run.first) < 0.4 * f.height) {
      return 0.5 * (head_x + 0.5 * (run.first + run.second));
    }
  }
  return head_x;
}

// One leg's centre line x = slope * y + offset, fitted on the shank rows.
struct LegLine {
  double slope = 0, offset = 0;
  bool fitted = false;
  double X(double y) const { return slope * y + offset; }
};

std::optional<LegLine> FitLine(const std::vector<cv::Point2d>& points) {
  if (points.size() < 3) return std::nullopt;
  double sy = 0, sx = 0, syy = 0, sxy = 0;
  for (const auto& p : points) {
    sy += p.y;
    sx += p.x;
    syy += p.y * p.y;
    sxy += p.x * p.y;
  }
  const double n = points.size(), denominator = n * syy - sy * sy;
  if (std::abs(denominator) < 1e-9) return std::nullopt;
  LegLine line;
  line.slope = (n * sxy - sy * sx) / denominator;
  line.offset = (sx - line.slope * sy) / n;
  line.fitted = true;
  return line;
}

// The background gap between the legs on row y near x: [first, last] background x bounded by foreground
// on both sides, or nullopt when x is on the person or no leg lies on one side.
std::optional<Run> GapAround(const cv::Mat& mask, int y, double x) {
  const std::vector<Run> runs = MaskRowRuns(mask, y);
  for (size_t i = 0; i + 1 < runs.size(); ++i) {
    const int gap_first = runs[i].second + 1, gap_last = runs[i + 1].first - 1;
    if (gap_first - 1 <= x && x <= gap_last + 1) return Run{gap_first, gap_last};
  }
  return std::nullopt;
}

struct Legs {
  LegLine line[2];                  // image-left [0] and image-right [1] leg
  std::optional<double> crotch_y;   // top row of the gap between the legs
};

Legs FindLegs(const cv::Mat& mask, const Frame& f, const FirstFrameOptions& options) {
  Legs legs;
  std::vector<cv::Point2d> centres[2];
  const int shank_top = static_cast<int>(f.YAt(0.30)), shank_bottom = static_cast<int>(f.YAt(0.07));
  double gap_x = f.centre_x;
  bool gap_seen = false;
  for (int y = shank_bottom; y >= shank_top; --y) {
    const std::vector<Run> runs = MaskRowRuns(mask, y);
    if (runs.empty()) continue;
    if (const auto gap = GapAround(mask, y, gap_x); gap && std::abs(0.5 * (gap->first + gap->second) - f.centre_x) < 0.15 * f.height) {
      gap_seen = true;
      gap_x = 0.5 * (gap->first + gap->second);
      for (const Run& run : runs) {
        if (run.second + 1 == gap->first) centres[0].emplace_back(0.5 * (run.first + run.second), y);
        if (run.first - 1 == gap->second) centres[1].emplace_back(0.5 * (run.first + run.second), y);
      }
    } else {
      // Legs together: the run over the centre line holds both; split it there.
      for (const Run& run : runs) {
        if (run.first <= f.centre_x && f.centre_x <= run.second) {
          centres[0].emplace_back(0.5 * (run.first + f.centre_x), y);
          centres[1].emplace_back(0.5 * (f.centre_x + run.second), y);
        }
      }
    }
  }
  for (int side = 0; side < 2; ++side) {
    if (auto line = FitLine(centres[side])) legs.line[side] = *line;
  }
  if (!gap_seen || !legs.line[0].fitted || !legs.line[1].fitted) return legs;
  // Follow the gap up to the crotch.
  const int lowest_crotch = static_cast<int>(f.YAt(options.min_crotch_height));
  const int highest_crotch = static_cast<int>(f.YAt(0.58));
  gap_x = 0.5 * (legs.line[0].X(shank_top) + legs.line[1].X(shank_top));
  int y = shank_top;
  for (; y >= highest_crotch; --y) {
    const auto gap = GapAround(mask, y, gap_x);
    if (!gap) break;
    gap_x = 0.5 * (gap->first + gap->second);
  }
  if (y < lowest_crotch && y > highest_crotch) legs.crotch_y = y + 0.5;
  return legs;
}

// One arm in the image: shoulder, elbow, wrist, and whether the silhouette placed it.
struct Arm {
  cv::Point2d shoulder, elbow, wrist;
  double axis_deg = 0;  // from hanging straight down, outward
  bool found = false;
};

// The shoulder joint on image side `side` (-1 left, +1 right): the table's place, moved to sit one arm
// radius inside the silhouette's outer edge at shoulder height and one arm radius below the top of the
// shoulder (people's shoulder widths vary more than the table's 0.129 H suggests).
// `arm_deg` is the arm's angle from hanging: a horizontal line crosses the arm's band over
// 1 / cos(arm_deg) of its thickness, and a raised arm hides the body's edge altogether.
cv::Point2d Shoulder(const cv::Mat& mask, const Frame& f, int side, double arm_deg) {
  const double arm_radius = kArmRadius * f.height;
  cv::Point2d shoulder(f.centre_x + side * a::kShoulderHalfWidth * f.height, f.YAt(a::kShoulder));
  if (arm_deg > 55) return shoulder;
  const double edge_inset = arm_radius / std::cos(arm_deg * M_PI / 180);
  // Outer edge of the body run at shoulder height; a run reaching far out is an arm raised to this
  // height, which hides the edge.
  for (const Run& run : MaskRowRuns(mask, static_cast<int>(std::lround(shoulder.y)))) {
    if (run.first > f.centre_x || run.second < f.centre_x) continue;
    const double edge = side > 0 ? run.second : run.first;
    const double half_width = std::abs(edge - f.centre_x);
    if (half_width > 0.05 * f.height && half_width < 0.20 * f.height) shoulder.x = edge - side * edge_inset;
  }
  // Top of the shoulder above the joint.
  const int column = static_cast<int>(std::lround(shoulder.x));
  if (column >= 0 && column < mask.cols) {
    for (int y = f.top; y < mask.rows; ++y) {
      if (!mask.at<uint8_t>(y, column)) continue;
      const double below_top = y + arm_radius;
      if (std::abs(below_top - shoulder.y) < 0.06 * f.height) shoulder.y = below_top;
      break;
    }
  }
  return shoulder;
}

// Follows the arm on image side `side` (-1 left, +1 right) from the shoulder: over directions from
// straight down (0) to above horizontal (130 deg), the arm is the outermost band of directions that stay
// inside the silhouette for most of an arm's length. Its tip gives the arm's length in this image.
Arm FollowArm(const cv::Mat& mask, const Frame& f, int side, cv::Point2d shoulder, const FirstFrameOptions& options) {
  Arm arm;
  // The table's shoulder can fall just outside a figure turned from the camera or with narrow shoulders
  // (a CMU rig at 30 degrees yaw: 8 px), where no direction stays inside: start from the nearest
  // silhouette pixel.
  cv::Point2f inside(shoulder);
  PullInside(mask, static_cast<int>(std::lround(2 * kArmRadius * f.height)), &inside);
  arm.shoulder = shoulder;  // kept if no arm is found
  const cv::Point2d start(inside);
  const double arm_length = (a::kUpperArm + a::kForearm + a::kHand) * f.height;
  const auto direction = [side](double degrees) {
    const double t = degrees * M_PI / 180;
    return cv::Point2d(side * std::sin(t), std::cos(t));
  };
  constexpr int kSteps = 131;
  std::vector<double> reach(kSteps);
  for (int d = 0; d < kSteps; ++d) reach[d] = ExitDistance(mask, start, direction(d), 1.3 * arm_length, 1);
  const double needed = options.min_arm_fraction * arm_length;
  int outer = -1;
  for (int d = kSteps - 1; d >= 0 && outer < 0; --d) {
    if (reach[d] >= needed) outer = d;
  }
  if (outer < 0) return arm;
  int inner = outer;
  while (inner > 0 && reach[inner - 1] >= needed) --inner;
  // An arm is about 0.07 H thick: when its band merges with the torso, take the half-width off the
  // outer edge instead of the band's middle.
  const double half_band = std::atan2(kArmRadius * f.height, 0.6 * arm_length) * 180 / M_PI;
  const double axis = std::max(0.5 * (inner + outer), outer - half_band);
  const cv::Point2d along = direction(axis);
  arm.shoulder = start;
  double tip = ExitDistance(mask, arm.shoulder, along, 1.3 * arm_length, 1);
  tip = std::clamp(tip, needed, 1.1 * arm_length);
  const double scale = tip / arm_length;
  arm.elbow = arm.shoulder + a::kUpperArm * f.height * scale * along;
  arm.wrist = arm.shoulder + (a::kUpperArm + a::kForearm) * f.height * scale * along;
  arm.axis_deg = axis;
  arm.found = true;
  return arm;
}

// The arm from the table's shoulder, then again from the shoulder that the arm's direction refines.
Arm FindArm(const cv::Mat& mask, const Frame& f, int side, const FirstFrameOptions& options) {
  const cv::Point2d table_shoulder(f.centre_x + side * a::kShoulderHalfWidth * f.height, f.YAt(a::kShoulder));
  const Arm first = FollowArm(mask, f, side, table_shoulder, options);
  const Arm second = FollowArm(mask, f, side, Shoulder(mask, f, side, first.found ? first.axis_deg : 0), options);
  return second.found ? second : first;
}

Expected<Frame> MeasureFrame(const cv::Mat& mask, int min_height_px) {
  if (mask.empty() || mask.type() != CV_8UC1) return MakeError(ErrorKind::kInternal, "first frame: mask must be CV_8UC1");
  const cv::Rect box = cv::boundingRect(mask);
  if (box.area() == 0) return MakeError(ErrorKind::kNoPerson, "first frame: the silhouette is empty");
  Frame f;
  f.top = box.y;
  f.floor = box.y + box.height - 1;
  f.height = box.height;
  if (f.height < min_height_px) {
    return MakeError(ErrorKind::kNoPerson, fmt::format("first frame: the person is {} px tall, under the {} px "
                                                       "needed to place joints", box.height, min_height_px));
  }
  f.centre_x = CentreLine(mask, f);
  return f;
}

}  // namespace

FrameUsability AssessFirstFrame(const cv::Mat& raw_mask, const FirstFrameOptions& options) {
  FrameUsability result;
  if (raw_mask.empty() || raw_mask.type() != CV_8UC1) {
    result.reason = "no silhouette";
    return result;
  }
  const cv::Mat mask = LargestBlobFilled(raw_mask);
  const auto frame = MeasureFrame(mask, options.min_height_px);
  if (!frame) {
    result.reason = frame.error().message;
    return result;
  }
  const Frame& f = *frame;
  const cv::Rect box = cv::boundingRect(mask);
  if (box.y <= 0 || box.x <= 0 || box.y + box.height >= mask.rows || box.x + box.width >= mask.cols) {
    result.reason = "the body touches the image border (not wholly in view)";
    return result;
  }
  if (box.width > 1.4 * f.height) {
    result.reason = "the silhouette is wider than tall: not an upright person";
    return result;
  }
  // Lean: head centre against the feet's centre.
  double feet_sum = 0, feet_count = 0;
  for (int y = static_cast<int>(f.YAt(0.06)); y <= f.floor; ++y) {
    for (const Run& run : MaskRowRuns(mask, y)) {
      feet_sum += 0.5 * (run.first + run.second) * (run.second - run.first + 1);
      feet_count += run.second - run.first + 1;
    }
  }
  const double lean = feet_count > 0 ? std::abs(feet_sum / feet_count - f.centre_x) / f.height : 1;
  // Symmetry: IoU with the mirror image about the centre line.
  cv::Mat mirrored;
  const cv::Mat flip_x = (cv::Mat_<double>(2, 3) << -1, 0, 2 * f.centre_x, 0, 1, 0);
  cv::warpAffine(mask, mirrored, flip_x, mask.size(), cv::INTER_NEAREST);
  const double symmetry = MaskIoU(mask, mirrored);
  result.score = symmetry * std::max(0.0, 1 - lean / options.max_lean);
  if (lean > options.max_lean) {
    result.reason = fmt::format("the body leans ({:.0f} % of its height between head and feet)", 100 * lean);
  } else if (symmetry < options.min_symmetry) {
    result.reason = fmt::format("the pose is not symmetric (mirror overlap {:.2f} < {:.2f})", symmetry, options.min_symmetry);
  } else {
    result.usable = true;
  }
  return result;
}

Expected<Pose2D> LocateFirstFrameJoints(const cv::Mat& raw_mask, Facing facing, const FirstFrameOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "first frame: invalid options");
  if (raw_mask.empty() || raw_mask.type() != CV_8UC1) return MakeError(ErrorKind::kInternal, "first frame: mask must be CV_8UC1");
  const cv::Mat mask = LargestBlobFilled(raw_mask);
  const auto frame = MeasureFrame(mask, options.min_height_px);
  if (!frame) return std::unexpected(frame.error());
  const Frame& f = *frame;
  const double H = f.height;

  // Legs: shank lines, crotch -> hip height; ankle and knee from the table's ankle height and equal
  // thigh and shank lengths (0.245 H, 0.246 H).
  const Legs legs = FindLegs(mask, f, options);
  const bool legs_found = legs.line[0].fitted && legs.line[1].fitted;
  const double hip_y =
      legs.crotch_y ? *legs.crotch_y - options.crotch_to_hip * H : f.YAt(options.hip_height_without_crotch);
  const double ankle_y = f.YAt(a::kAnkle);
  const double knee_y = 0.5 * (hip_y + ankle_y);
  cv::Point2d hip[2], knee[2], ankle[2];
  for (int side = 0; side < 2; ++side) {
    const int sign = side == 0 ? -1 : 1;
    const double table_hip_x = f.centre_x + sign * 0.5 * a::kHipWidth * H;
    if (legs_found) {
      const LegLine& line = legs.line[side];
      // The shank line extended to the hip, kept within a plausible pelvis.
      const double hip_offset = std::clamp(sign * (line.X(hip_y) - f.centre_x), 0.03 * H, 0.14 * H);
      hip[side] = {f.centre_x + sign * hip_offset, hip_y};
      knee[side] = {line.X(knee_y), knee_y};
      ankle[side] = {line.X(ankle_y), ankle_y};
    } else {
      hip[side] = {table_hip_x, hip_y};
      knee[side] = {table_hip_x, knee_y};
      ankle[side] = {table_hip_x, ankle_y};
    }
  }
  Arm arm[2] = {FindArm(mask, f, -1, options), FindArm(mask, f, +1, options)};
  for (int side = 0; side < 2; ++side) {
    if (arm[side].found) continue;
    // Not found (occluded, bent): hanging straight down from the table shoulder.
    const cv::Point2d down(0, 1);
    arm[side].elbow = arm[side].shoulder + a::kUpperArm * H * down;
    arm[side].wrist = arm[side].shoulder + (a::kUpperArm + a::kForearm) * H * down;
  }

  Pose2D pose;
  const auto set = [&pose](int joint, cv::Point2d p, float confidence) {
    pose.joint_in_image_px[joint] = cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y));
    pose.confidence[joint] = confidence;
  };
  const cv::Point2d hip_centre = 0.5 * (hip[0] + hip[1]);
  const cv::Point2d chest(f.centre_x, f.YAt(a::kChest));
  set(body::kHead, {f.centre_x, f.YAt(a::kHeadCentre)}, 1);
  set(body::kNeck, {f.centre_x, f.YAt(a::kNeck)}, 1);
  set(body::kChest, chest, 1);
  const double navel = (a::kAbdomen - a::kHip) / (a::kChest - a::kHip);
  set(body::kAbdomen, hip_centre + navel * (chest - hip_centre), 1);
  // Image side holding the subject's left: the right (1) when they face the camera.
  const int left = facing == Facing::kFront ? 1 : 0, right = 1 - left;
  const float arm_confidence[2] = {arm[0].found ? 1.0f : 0.5f, arm[1].found ? 1.0f : 0.5f};
  const float leg_confidence = legs_found ? 1.0f : 0.5f;
  const float hip_confidence = legs.crotch_y ? leg_confidence : 0.5f;
  set(body::kLeftShoulder, arm[left].shoulder, 1);
  set(body::kLeftElbow, arm[left].elbow, arm_confidence[left]);
  set(body::kLeftWrist, arm[left].wrist, arm_confidence[left]);
  set(body::kRightShoulder, arm[right].shoulder, 1);
  set(body::kRightElbow, arm[right].elbow, arm_confidence[right]);
  set(body::kRightWrist, arm[right].wrist, arm_confidence[right]);
  set(body::kLeftHip, hip[left], hip_confidence);
  set(body::kLeftKnee, knee[left], leg_confidence);
  set(body::kLeftAnkle, ankle[left], leg_confidence);
  set(body::kRightHip, hip[right], hip_confidence);
  set(body::kRightKnee, knee[right], leg_confidence);
  set(body::kRightAnkle, ankle[right], leg_confidence);
  return pose;
}

}  // namespace vid2rig
