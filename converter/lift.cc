#include "converter/lift.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "converter/sign_solver.h"
#include "skeleton/anthropometry.h"
#include "skeleton/body_model.h"

namespace vid2rig {
namespace {

using body::kParents;
constexpr int kJoints = body::kJointCount;
constexpr double kDegree = M_PI / 180;
constexpr double kMaxTorsoRaise = 1.15;    // torso/head bone: at most this x its first-frame image length
constexpr double kMaxLimbOverTable = 1.1;  // limb bone: at most this x the anthropometric length

double Percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(fraction * (values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

double ImageBonePx(const Pose2D& pose, int joint) {
  const cv::Point2f d = pose.joint_in_image_px[joint] - pose.joint_in_image_px[kParents[joint]];
  return std::hypot(d.x, d.y);
}

// How much of each bone's |dz| to keep, per frame. A bone keeps its sign over a run of frames where |dz|
// stays above the flip threshold; the evidence for that sign is the least, over the run, of how much
// more the best path with the bone's other sign costs (min-marginals: angle limits, priors and
// continuity together). Without enough evidence the sign is a coin toss, and a wrong sign costs 2 |dz|
// where dz = 0 costs |dz|: the expected error is least with a depth of (2 p - 1) |dz|, about 0 for p near
// 1/2. So undecided runs keep only `undecided_sign_scale` of their |dz| (docs/depth-and-tracking.md).
// The min-marginals also cover the mirror case of a limb (both bones flipped), so the lower bone of a limb
// whose upper bone is undecided is judged on its own evidence.
std::vector<std::vector<double>> SignConfidenceScale(const SignProblem& p, const SignPath& path,
                                   const std::vector<std::array<double, kJoints>>& abs_dz, const LiftOptions& o) {
  const int frames = static_cast<int>(path.state.size());
  std::vector<std::vector<double>> keep(frames, std::vector<double>(p.bones.size(), 1.0));
  for (size_t i = 0; i < p.bones.size(); ++i) {
    const int j = p.bones[i];
    for (int start = 0; start < frames;) {
      // A frame where the sign may flip is a run of its own.
      const bool free = abs_dz[start][j] <= o.max_sign_flip_dz_m;
      int end = start;
      double evidence = std::numeric_limits<double>::infinity();
      for (; end < frames && (end == start || (!free && abs_dz[end][j] > o.max_sign_flip_dz_m)); ++end) {
        const int chosen = path.state[end];
        double flipped = std::numeric_limits<double>::infinity();
        for (int s = 0; s < p.states; ++s) {
          if (p.sign[s][i] != p.sign[chosen][i]) flipped = std::min(flipped, path.margin[end][s]);
        }
        evidence = std::min(evidence, flipped - path.margin[end][chosen]);
      }
      if (evidence < o.min_sign_evidence) {
        for (int t = start; t < end; ++t) keep[t][i] = o.undecided_sign_scale;
      }
      start = end;
    }
  }
  return keep;
}

double Angle(const glm::dvec3& a, const glm::dvec3& b) {
  const double la = glm::length(a), lb = glm::length(b);
  if (la < 1e-9 || lb < 1e-9) return 0;
  return std::acos(std::clamp(glm::dot(a, b) / (la * lb), -1.0, 1.0));
}

// Unit part of `v` perpendicular to the unit vector `axis` (zero if v is along it).
glm::dvec3 Perpendicular(const glm::dvec3& v, const glm::dvec3& axis) {
  const glm::dvec3 r = v - glm::dot(v, axis) * axis;
  const double l = glm::length(r);
  return l < 1e-9 ? glm::dvec3(0) : r / l;
}

// Angle-limit cost of a two-bone limb root -> mid -> end, with the body's forward and down directions.
// Elbow: flexion 0-160 degrees toward the front; knee: 0-130 toward the back; hip: extension <= 15;
// shoulder: extension <= 60.
double LimbCost(bool is_leg, const glm::dvec3& root, const glm::dvec3& mid, const glm::dvec3& end,
                const glm::dvec3& forward, const glm::dvec3& down, const LiftOptions& o) {
  const glm::dvec3 upper = mid - root, lower = end - mid;
  const double flexion = Angle(upper, lower);
  const double ul = glm::length(upper);
  const glm::dvec3 bend = ul < 1e-9 ? glm::dvec3(0) : Perpendicular(lower, upper / ul);
  double violation = 0;
  if (is_leg) {
    violation += flexion * std::max(0.0, glm::dot(bend, forward));  // knee bending forward
    violation += std::max(0.0, flexion - 130 * kDegree);
    const double extension = std::atan2(-glm::dot(upper, forward), glm::dot(upper, down));
    violation += std::max(0.0, extension - 15 * kDegree);
  } else {
    violation += flexion * std::max(0.0, -glm::dot(bend, forward));  // elbow bending backward
    violation += std::max(0.0, flexion - 160 * kDegree);
    const double extension = std::atan2(-glm::dot(upper, forward), glm::dot(upper, down));
    violation += std::max(0.0, extension - 60 * kDegree);  // shoulder extension, arm behind the back
  }
  // Weak prior: arms and thighs work in front of the body more than behind it (a tie-breaker where the
  // limits allow both, e.g. a straight arm reaching forward or back).
  const double behind = ul < 1e-9 ? 0 : std::max(0.0, -glm::dot(upper, forward) / ul);
  return o.angle_limit_weight * violation + o.prior_weight * behind;
}

struct Frames {
  std::vector<std::array<glm::dvec3, kJoints>> xy;  // z still 0
  std::vector<std::array<double, kJoints>> abs_dz;
  std::vector<std::array<bool, kJoints>> clamped;
};

bool IsLimbBone(int j) {
  return j == body::kLeftElbow || j == body::kLeftWrist || j == body::kRightElbow || j == body::kRightWrist ||
         j == body::kLeftKnee || j == body::kLeftAnkle || j == body::kRightKnee || j == body::kRightAnkle;
}

Frames ImageToMetres(const std::vector<Pose2D>& poses, const BodyScale& scale, const LiftOptions& options) {
  Frames f;
  for (size_t t = 0; t < poses.size(); ++t) {
    const Pose2D& pose = poses[t];
    const double s0 = scale.pixels_per_metre;
    const double s = s0 * (t < scale.scale_over_first.size() ? scale.scale_over_first[t] : 1.0);
    auto& xy = f.xy.emplace_back();
    // The root follows the image at the first frame's scale (the contract); the body about it at this
    // frame's.
    const cv::Point2f& root = pose.joint_in_image_px[body::kAbdomen];
    const glm::dvec3 root_m((root.x - scale.origin_u_px) / s0, (scale.floor_v_px - root.y) / s0, 0);
    for (int j = 0; j < kJoints; ++j) {
      const cv::Point2f& p = pose.joint_in_image_px[j];
      xy[j] = root_m + glm::dvec3((p.x - root.x) / s, (root.y - p.y) / s, 0);
    }
    auto& dz = f.abs_dz.emplace_back();
    auto& clamped = f.clamped.emplace_back();
    dz[0] = 0;
    clamped[0] = false;
    for (int j = 1; j < kJoints; ++j) {
      const glm::dvec3 d = xy[j] - xy[kParents[j]];
      const double d2 = d.x * d.x + d.y * d.y, l2 = scale.bone_length_m[j] * scale.bone_length_m[j];
      // Flag only a real excess (0.1 mm), not the rounding of a bone lying exactly in the image plane.
      clamped[j] = std::sqrt(d2) > scale.bone_length_m[j] + 1e-4;
      const double deadband = IsLimbBone(j) ? options.limb_deadband : options.torso_deadband;
      const double margin_m = IsLimbBone(j) ? options.limb_noise_margin_m : 0;
      const double d_read_m = std::sqrt(d2) / (1 - deadband) + margin_m;
      const double d2_read = d_read_m * d_read_m;
      dz[j] = d2_read >= l2 ? 0 : std::sqrt(l2 - d2_read);
    }
  }
  return f;
}

// Torso: states are (lean, shoulder pair, hip pair) bits: bit 0 lean (0 = chest and neck forward of the
// abdomen), bits 1-2 the left and right shoulder (0 = forward of the chest), bits 3-4 the hips (0 = forward).
constexpr int kTorsoBones[] = {body::kChest, body::kNeck, body::kLeftShoulder, body::kRightShoulder,
                               body::kLeftHip, body::kRightHip};
constexpr int kTorsoStates = 32;
static_assert(kTorsoStates <= kMaxSignStates);

int TorsoSign(int state, int joint) {
  const auto bit = [state](int b) { return (state >> b) & 1 ? -1 : 1; };
  switch (joint) {
    case body::kChest:
    case body::kNeck: return bit(0);
    case body::kLeftShoulder: return bit(1);
    case body::kRightShoulder: return bit(2);
    case body::kLeftHip: return bit(3);
    case body::kRightHip: return bit(4);
    default: return 1;
  }
}

// How far the torso points' z (relative to the abdomen) are from those of a rigid torso turned out of the
// image plane: z = a x + b y fitted by least squares (a = turn about the vertical, b = lean). RMS, metres.
double RigidityResidual(const std::array<glm::dvec3, kJoints>& xy, const std::array<double, kJoints>& z) {
  double sxx = 0, sxy = 0, syy = 0, sxz = 0, syz = 0;
  for (int j : kTorsoBones) {
    const glm::dvec3 p = xy[j] - xy[body::kAbdomen];
    sxx += p.x * p.x, sxy += p.x * p.y, syy += p.y * p.y, sxz += p.x * z[j], syz += p.y * z[j];
  }
  const double det = sxx * syy - sxy * sxy;
  if (std::abs(det) < 1e-12) return 0;
  const double a = (syy * sxz - sxy * syz) / det, b = (sxx * syz - sxy * sxz) / det;
  double sum = 0;
  for (int j : kTorsoBones) {
    const glm::dvec3 p = xy[j] - xy[body::kAbdomen];
    sum += std::pow(z[j] - a * p.x - b * p.y, 2);
  }
  return std::sqrt(sum / std::size(kTorsoBones));
}

// The subject's image scale over the first frame's, per frame. The first frame is upright (the first-frame
// placement needs it), so its torso (neck to hip centre) and legs (hip to ankle) lie in the image plane: each
// later image length over its first is then at most the scale ratio (Taylor's bound), shorter when the
// torso leans or a leg bends or swings, so the largest of the three bounds it best (each against its median
// over the 11 frames around the first). A bound with a joint of confidence 0 is not used (a lost joint
// drifts). A running median over up to 31 frames (a second at 30 fps; centred, so a steady change is not
// lagged, and at least 11 frames near the clip's ends) takes out the tracking noise, and changes within 5 %
// count as none: the largest of three noisy ratios is biased up. A real change comes out up to 5 % short.
// The first frame is 1: its s and L are measured there.
std::vector<double> ScaleOverFirst(const std::vector<Pose2D>& poses, int first_frame) {
  constexpr double kDeadband = 0.05;
  constexpr int kHalfWindow = 15, kMinHalfWindow = 5;
  struct Bound { int from_a, from_b, to; };  // image length from the midpoint of (a, b) to `to`
  constexpr Bound kBounds[] = {{body::kLeftHip, body::kRightHip, body::kNeck},
                               {body::kLeftHip, body::kLeftHip, body::kLeftAnkle},
                               {body::kRightHip, body::kRightHip, body::kRightAnkle}};
  const auto length_px = [](const Pose2D& p, const Bound& b) {
    const cv::Point2f from = 0.5f * (p.joint_in_image_px[b.from_a] + p.joint_in_image_px[b.from_b]);
    const cv::Point2f d = p.joint_in_image_px[b.to] - from;
    return std::max(1.0, double(std::hypot(d.x, d.y)));
  };
  const auto seen = [](const Pose2D& p, const Bound& b) {
    return p.confidence[b.from_a] > 0 && p.confidence[b.from_b] > 0 && p.confidence[b.to] > 0;
  };
  const int frames = static_cast<int>(poses.size());
  // Each bound's reference: its median over the frames around the first (one frame's noise would bias every
  // ratio of the clip).
  std::array<double, std::size(kBounds)> reference_px{};
  for (size_t i = 0; i < std::size(kBounds); ++i) {
    std::vector<double> near;
    for (int k = std::max(0, first_frame - kMinHalfWindow); k <= std::min(frames - 1, first_frame + kMinHalfWindow); ++k) {
      if (seen(poses[k], kBounds[i])) near.push_back(length_px(poses[k], kBounds[i]));
    }
    if (!near.empty() && seen(poses[first_frame], kBounds[i])) reference_px[i] = Percentile(std::move(near), 0.5);
  }
  std::vector<double> raw(frames, std::numeric_limits<double>::quiet_NaN());  // NaN: no bound seen
  for (int t = 0; t < frames; ++t) {
    for (size_t i = 0; i < std::size(kBounds); ++i) {
      if (reference_px[i] <= 0 || !seen(poses[t], kBounds[i])) continue;
      const double r = length_px(poses[t], kBounds[i]) / reference_px[i];
      raw[t] = std::isnan(raw[t]) ? r : std::max(raw[t], r);
    }
  }
  std::vector<double> median(frames, 1.0);
  for (int t = 0; t < frames; ++t) {
    const int half = std::max(kMinHalfWindow, std::min({kHalfWindow, t, frames - 1 - t}));
    std::vector<double> window;
    for (int k = std::max(0, t - half); k <= std::min(frames - 1, t + half); ++k) {
      if (!std::isnan(raw[k])) window.push_back(raw[k]);
    }
    if (!window.empty()) median[t] = Percentile(std::move(window), 0.5);
  }
  std::vector<double> ratio(frames);
  for (int t = 0; t < frames; ++t) {
    const double beyond = std::max(0.0, std::abs(median[t] - 1) - kDeadband);
    ratio[t] = std::clamp(1 + (median[t] > 1 ? beyond : -beyond), 0.5, 2.0);
  }
  ratio[first_frame] = 1;  // the reference by definition (its s and L are measured there)
  return ratio;
}

// The abdomen's sideways image speed per frame, m/s (+ = to the image's right).
std::vector<double> TravelSpeedsMps(const Frames& f, double frames_per_second, const LiftOptions& o) {
  const int frames = static_cast<int>(f.xy.size());
  const int half_window_frames = std::max(1, static_cast<int>(std::lround(o.travel_window_s * frames_per_second)));
  std::vector<double> speed_mps(frames, 0.0);
  for (int t = 0; t < frames; ++t) {
    const int a = std::max(0, t - half_window_frames), b = std::min(frames - 1, t + half_window_frames);
    if (b > a) speed_mps[t] = (f.xy[b][body::kAbdomen].x - f.xy[a][body::kAbdomen].x) * frames_per_second / (b - a);
  }
  return speed_mps;
}

}  // namespace

bool LiftOptions::Check() const {
  return torso_deadband >= 0 && torso_deadband < 1 && limb_deadband >= 0 && limb_deadband < 1 &&
         max_sign_flip_dz_m >= 0 && min_sign_evidence >= 0 && undecided_sign_scale >= 0 &&
         undecided_sign_scale <= 1 && angle_limit_weight >= 0 && acceleration_weight >= 0 && prior_weight >= 0 && rigidity_weight >= 0 &&
         hard_flip_cost > 0 && limb_noise_margin_m >= 0 && travel_weight >= 0 && min_travel_speed_mps >= 0 &&
         full_travel_speed_mps > min_travel_speed_mps && travel_window_s > 0 && max_back_lean_deg >= 0 &&
         max_back_lean_deg <= 180;
}

BodyScale EstimateBodyScale(const std::vector<Pose2D>& poses, double subject_height_m, int first_frame) {
  namespace a = anthropometry;
  BodyScale scale;
  if (poses.empty() || subject_height_m <= 0) return scale;
  first_frame = std::clamp(first_frame, 0, static_cast<int>(poses.size()) - 1);
  const Pose2D& p0 = poses[first_frame];
  const double ankle_v = (p0.joint_in_image_px[body::kLeftAnkle].y + p0.joint_in_image_px[body::kRightAnkle].y) / 2;
  const double figure_px = ankle_v - p0.joint_in_image_px[body::kHead].y;
  const double s = std::max(1e-6, figure_px / ((a::kHeadCentre - a::kAnkle) * subject_height_m));
  scale.pixels_per_metre = s;
  scale.floor_v_px = ankle_v + a::kAnkle * subject_height_m * s;
  scale.origin_u_px = p0.joint_in_image_px[body::kAbdomen].x;
  // A subject walking toward or away from a perspective camera changes size in the image: every frame's
  // body is measured at its own scale (the root still follows the image at the first frame's).
  scale.scale_over_first = ScaleOverFirst(poses, first_frame);
  // The raise over the first frame is capped: a tracked joint that drifts makes its bones long for many
  // frames, which a percentile does not reject, and an over-long L gives every frame a false depth. Torso
  // and head bones barely change their image length relative to the upright first frame; a limb may have
  // been foreshortened there, so it may rise to its anthropometric length (with room for proportions).
  const Skeleton standard = body::StandardSkeleton(subject_height_m);
  std::array<double, kJoints> length_m{};
  for (int j = 1; j < kJoints; ++j) {
    std::vector<double> samples;
    for (size_t t = 0; t < poses.size(); ++t) {
      const Pose2D& pose = poses[t];
      if (pose.confidence[j] > 0 && pose.confidence[kParents[j]] > 0) {
        samples.push_back(ImageBonePx(pose, j) / (s * scale.scale_over_first[t]));
      }
    }
    const double first_m = ImageBonePx(p0, j) / s;
    double cap_m = kMaxTorsoRaise * first_m;
    if (IsLimbBone(j)) cap_m = std::max(cap_m, kMaxLimbOverTable * glm::length(standard.rest_offsets_m[j]));
    length_m[j] = std::max(first_m, std::min(Percentile(samples, 0.95), cap_m));
  }
  // Not symmetrised: real bodies (and mocap skeletons) differ left to right by a few centimetres.
  scale.bone_length_m = length_m;
  return scale;
}

Expected<LiftResult> LiftSequenceDetailed(const std::vector<Pose2D>& poses, double frames_per_second,
                                          const BodyScale& scale, Facing facing, const LiftOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "lift: invalid options");
  if (!(frames_per_second > 0)) {
    return MakeError(ErrorKind::kInput, fmt::format("lift: frame rate {} is not positive", frames_per_second));
  }
  if (!(scale.pixels_per_metre > 0)) {
    return MakeError(ErrorKind::kInput, fmt::format("lift: scale {} pixels per metre is not positive",
                                                    scale.pixels_per_metre));
  }
  if (poses.empty()) return LiftResult{};
  if (!scale.scale_over_first.empty()) {
    if (scale.scale_over_first.size() != poses.size()) {
      return MakeError(ErrorKind::kInput, fmt::format("lift: {} per-frame scales for {} frames",
                                                      scale.scale_over_first.size(), poses.size()));
    }
    for (double r : scale.scale_over_first) {
      if (!(r > 0) || !std::isfinite(r)) return MakeError(ErrorKind::kInput, fmt::format("lift: per-frame scale {}", r));
    }
  }
  const Frames f = ImageToMetres(poses, scale, options);
  const int frames = static_cast<int>(poses.size());
  const double forward_z = facing == Facing::kFront ? 1 : -1;
  std::vector<std::array<glm::dvec3, kJoints>> world = f.xy;
  const auto place = [&](int t, int joint, int sign, double keep) {
    world[t][joint].z = world[t][kParents[joint]].z + sign * keep * forward_z * f.abs_dz[t][joint];
  };

  // 1. Torso (abdomen at z = 0).
  SignProblem torso;
  torso.states = kTorsoStates;
  torso.joints = static_cast<int>(std::size(kTorsoBones));
  torso.bones.assign(std::begin(kTorsoBones), std::end(kTorsoBones));
  torso.sign.resize(kTorsoStates);
  for (int s = 0; s < kTorsoStates; ++s) {
    for (int j : kTorsoBones) torso.sign[s].push_back(TorsoSign(s, j));
  }
  const auto& L = scale.bone_length_m;
  const std::vector<double> travel_mps = TravelSpeedsMps(f, frames_per_second, options);
  // The balance limit holds for a body on its feet: neck above the abdomen and the ankles well below the
  // hips (a third of a leg, which a deep crouch keeps). Lying, a handstand or a cartwheel is left to
  // continuity.
  std::vector<bool> standing(frames);
  const double leg_m = 0.5 * (L[body::kLeftKnee] + L[body::kLeftAnkle] + L[body::kRightKnee] + L[body::kRightAnkle]);
  for (int t = 0; t < frames; ++t) {
    const auto& xy = f.xy[t];
    const double hips_y = 0.5 * (xy[body::kLeftHip].y + xy[body::kRightHip].y);
    const double ankles_y = 0.5 * (xy[body::kLeftAnkle].y + xy[body::kRightAnkle].y);
    standing[t] = xy[body::kNeck].y > xy[body::kAbdomen].y && hips_y - ankles_y > leg_m / 3;
  }
  for (int t = 0; t < frames; ++t) {
    const auto& dz = f.abs_dz[t];
    const double travel_strength =
        std::clamp((std::abs(travel_mps[t]) - options.min_travel_speed_mps) /
                       (options.full_travel_speed_mps - options.min_travel_speed_mps), 0.0, 1.0);
    auto& unary = torso.unary.emplace_back(kTorsoStates, 0.0);
    auto& z = torso.joint_z.emplace_back();
    z.reserve(kTorsoStates * torso.joints);
    for (int s = 0; s < kTorsoStates; ++s) {
      std::array<double, kJoints> torso_z{};
      for (int j : kTorsoBones) torso_z[j] = torso_z[kParents[j]] + TorsoSign(s, j) * forward_z * dz[j];
      // Rigid torso (residual in units of 5 cm), and a weak preference for leaning forward over back.
      unary[s] = options.rigidity_weight * RigidityResidual(f.xy[t], torso_z) / 0.05;
      if (s & 1) unary[s] += options.prior_weight * dz[body::kChest] / std::max(1e-9, L[body::kChest]);
      if (standing[t]) {
        const double up_m = f.xy[t][body::kNeck].y - f.xy[t][body::kAbdomen].y;
        const double back_m = -forward_z * torso_z[body::kNeck];
        const double back_lean = std::atan2(back_m, std::max(1e-9, up_m));
        unary[s] += options.angle_limit_weight * std::max(0.0, back_lean - options.max_back_lean_deg * kDegree);
      }
      if (travel_strength > 0) {
        // Travelling right (+x), the left shoulder and hip are behind their parents and the right ones in
        // front. Each side on its own: a cost on the left-right difference alone leaves "both forward" free.
        const double travel_sign = travel_mps[t] > 0 ? 1 : -1;
        for (auto [joint, far_when_right] : {std::pair{body::kLeftShoulder, 1}, std::pair{body::kLeftHip, 1},
                                             std::pair{body::kRightShoulder, -1}, std::pair{body::kRightHip, -1}}) {
          const double wrong_m = std::max(0.0, far_when_right * travel_sign * (torso_z[joint] - torso_z[kParents[joint]]));
          unary[s] += options.travel_weight * travel_strength * wrong_m / 0.05;
        }
      }
      for (int j : kTorsoBones) z.push_back(torso_z[j]);
    }
  }
  const SignPath torso_path = SolveSigns(torso, f.abs_dz, options);
  const auto torso_keep = SignConfidenceScale(torso, torso_path, f.abs_dz, options);
  for (int t = 0; t < frames; ++t) {
    world[t][body::kAbdomen].z = 0;
    for (size_t i = 0; i < torso.bones.size(); ++i) {  // parents come first in this list
      place(t, torso.bones[i], TorsoSign(torso_path.state[t], torso.bones[i]), torso_keep[t][i]);
    }
  }

  // 2. Head: one bone, leaning forward preferred.
  SignProblem head;
  head.states = 2;
  head.joints = 1;
  head.bones = {body::kHead};
  head.sign = {{1}, {-1}};
  for (int t = 0; t < frames; ++t) {
    const double dz = f.abs_dz[t][body::kHead], neck_z = world[t][body::kNeck].z;
    head.unary.push_back({0.0, options.prior_weight * dz / std::max(1e-9, L[body::kHead])});
    head.joint_z.push_back({neck_z + forward_z * dz, neck_z - forward_z * dz});
  }
  const SignPath head_path = SolveSigns(head, f.abs_dz, options);
  const auto head_keep = SignConfidenceScale(head, head_path, f.abs_dz, options);
  for (int t = 0; t < frames; ++t) place(t, body::kHead, head.sign[head_path.state[t]][0], head_keep[t][0]);

  // 3. Limbs: two-bone chains, four sign cases each, judged by the joint-angle limits in the torso's frame.
  struct Limb { int root, mid, end; bool is_leg; };
  constexpr Limb kLimbs[] = {{body::kLeftShoulder, body::kLeftElbow, body::kLeftWrist, false},
                             {body::kRightShoulder, body::kRightElbow, body::kRightWrist, false},
                             {body::kLeftHip, body::kLeftKnee, body::kLeftAnkle, true},
                             {body::kRightHip, body::kRightKnee, body::kRightAnkle, true}};
  for (const Limb& limb : kLimbs) {
    SignProblem p;
    p.states = 4;
    p.joints = 2;
    p.bones = {limb.mid, limb.end};
    p.sign = {{1, 1}, {-1, 1}, {1, -1}, {-1, -1}};
    for (int t = 0; t < frames; ++t) {
      const auto& w = world[t];
      const int left = limb.is_leg ? body::kLeftHip : body::kLeftShoulder;
      const int right = limb.is_leg ? body::kRightHip : body::kRightShoulder;
      const glm::dvec3 up = w[body::kNeck] - w[body::kAbdomen];
      glm::dvec3 forward = glm::cross(w[left] - w[right], up);
      const double fl = glm::length(forward);
      forward = fl < 1e-9 ? glm::dvec3(0, 0, forward_z) : forward / fl;
      if (forward.z * forward_z < 0) forward = -forward;  // facing decides which way is front
      const double ul = glm::length(up);
      const glm::dvec3 down = ul < 1e-9 ? glm::dvec3(0, -1, 0) : -up / ul;
      auto& unary = p.unary.emplace_back(4, 0.0);
      auto& z = p.joint_z.emplace_back();
      for (int s = 0; s < 4; ++s) {
        glm::dvec3 mid = w[limb.mid], end = w[limb.end];
        mid.z = w[limb.root].z + p.sign[s][0] * forward_z * f.abs_dz[t][limb.mid];
        end.z = mid.z + p.sign[s][1] * forward_z * f.abs_dz[t][limb.end];
        unary[s] = LimbCost(limb.is_leg, w[limb.root], mid, end, forward, down, options);
        z.insert(z.end(), {mid.z, end.z});
      }
    }
    const SignPath path = SolveSigns(p, f.abs_dz, options);
    const auto keep = SignConfidenceScale(p, path, f.abs_dz, options);
    for (int t = 0; t < frames; ++t) {
      place(t, limb.mid, p.sign[path.state[t]][0], keep[t][0]);
      place(t, limb.end, p.sign[path.state[t]][1], keep[t][1]);
    }
  }

  LiftResult result;
  result.clamped = f.clamped;
  result.abs_dz_m = f.abs_dz;
  for (const auto& w : world) {
    Pose3D& pose = result.poses.emplace_back();
    for (int j = 0; j < kJoints; ++j) pose[j] = glm::vec3(w[j]);
  }
  return result;
}

Expected<std::vector<Pose3D>> LiftSequence(const std::vector<Pose2D>& poses, double frames_per_second,
                                           const BodyScale& scale, Facing facing, const LiftOptions& options) {
  auto result = LiftSequenceDetailed(poses, frames_per_second, scale, facing, options);
  if (!result) return std::unexpected(result.error());
  return std::move(result->poses);
}

}  // namespace vid2rig
