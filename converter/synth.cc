#include "converter/synth.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "converter/video_source.h"
#include "skeleton/anthropometry.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/retarget.h"

namespace vid2rig {
namespace {

using namespace body;
namespace anth = anthropometry;

constexpr glm::dvec3 kUp(0, 1, 0);

glm::dvec3 D(const glm::vec3& v) { return glm::dvec3(v); }

// ---------------------------------------------------------------------------------------------------
// The take to render.

// Mirror pairs of the body model (left joint, right joint).
constexpr std::pair<Joint, Joint> kMirrorPairs[] = {{kLeftShoulder, kRightShoulder}, {kLeftElbow, kRightElbow},
                                                    {kLeftWrist, kRightWrist},       {kLeftHip, kRightHip},
                                                    {kLeftKnee, kRightKnee},         {kLeftAnkle, kRightAnkle}};

glm::vec3 Mirrored(const glm::vec3& v) { return {-v.x, v.y, v.z}; }

// Averages left and right offsets (mirrored through x = 0) and puts the spine on x = 0, so the rest
// T-pose, and any pose with mirrored rotations, is exactly symmetric.
void Symmetrize(Skeleton* skeleton) {
  auto average = [](auto* left, auto* right) {
    const glm::vec3 mean = 0.5f * (*left + Mirrored(*right));
    *left = mean;
    *right = Mirrored(mean);
  };
  for (auto [left, right] : kMirrorPairs) {
    average(&skeleton->rest_offsets_m[left], &skeleton->rest_offsets_m[right]);
    auto& left_end = skeleton->end_sites_m[left];
    auto& right_end = skeleton->end_sites_m[right];
    if (left_end && right_end) average(&*left_end, &*right_end);
  }
  for (Joint j : {kChest, kNeck, kHead}) skeleton->rest_offsets_m[j].x = 0;
  if (skeleton->end_sites_m[kHead]) skeleton->end_sites_m[kHead]->x = 0;
}

// Standing height of a body-model skeleton from its rest pose (head centre above the lowest ankle).
double RestHeight(const Skeleton& skeleton) {
  const std::vector<glm::vec3> rest = RestJointPositions(skeleton);
  const double head_to_ankle = rest[kHead].y - std::min(rest[kLeftAnkle].y, rest[kRightAnkle].y);
  return head_to_ankle / (anth::kHeadCentre - anth::kAnkle);
}

// Which way the body faces in a world pose: horizontal, unit (the subject's left is +X when it is +Z).
glm::dvec3 BodyForward(const std::vector<glm::vec3>& joint_in_world_m) {
  const glm::dvec3 lateral = D(joint_in_world_m[kLeftHip] - joint_in_world_m[kRightHip]) +
                             D(joint_in_world_m[kLeftShoulder] - joint_in_world_m[kRightShoulder]);
  glm::dvec3 forward = glm::cross(lateral, kUp);
  forward.y = 0;
  const double length = glm::length(forward);
  return length > 1e-9 ? forward / length : glm::dvec3(0, 0, 1);
}

std::vector<glm::vec3> FramePositions(const Skeleton& skeleton, const Animation& animation, int frame) {
  WorldPose pose;
  ForwardKinematicsJob{&skeleton, &animation, frame, &pose}.Run();
  return pose.joint_in_world_m;
}

glm::quat ShortSlerp(const glm::quat& a, glm::quat b, float w) {
  if (glm::dot(a, b) < 0) b = -b;
  return glm::normalize(glm::slerp(a, b, w));
}

// The animation resampled to `fps` (slerp of rotations, lerp of the root), spanning the same time.
Animation Resample(const Animation& source, int joints, double fps) {
  Animation out;
  out.fps = fps;
  const double duration_s = (source.frame_count - 1) / source.fps;
  out.frame_count = static_cast<int>(std::floor(duration_s * fps + 1e-6)) + 1;
  for (int k = 0; k < out.frame_count; ++k) {
    const double t = std::min(k / fps * source.fps, double(source.frame_count - 1));
    const int i0 = static_cast<int>(std::floor(t));
    const int i1 = std::min(i0 + 1, source.frame_count - 1);
    const float w = static_cast<float>(t - i0);
    out.root_translations_m.push_back(glm::mix(source.root_translations_m[i0], source.root_translations_m[i1], w));
    for (int j = 0; j < joints; ++j) {
      out.local_rotations.push_back(ShortSlerp(source.Rotation(i0, j, joints), source.Rotation(i1, j, joints), w));
    }
  }
  return out;
}

// The symmetric frontal start pose: T-pose with the arms lowered to `arm_angle_deg` from the body.
std::vector<glm::quat> HoldRotations(double arm_angle_deg) {
  std::vector<glm::quat> rotations(kJointCount, glm::quat(1, 0, 0, 0));
  const float lower = static_cast<float>(glm::radians(90.0 - arm_angle_deg));
  rotations[kLeftShoulder] = glm::angleAxis(-lower, glm::vec3(0, 0, 1));  // +X arm turns down
  rotations[kRightShoulder] = glm::angleAxis(lower, glm::vec3(0, 0, 1));  // -X arm turns down
  return rotations;
}

float LowestAnkle(const std::vector<glm::vec3>& positions) {
  float lowest = INFINITY;
  for (size_t k = 0; k + kJointCount <= positions.size(); k += kJointCount) {
    lowest = std::min({lowest, positions[k + kLeftAnkle].y, positions[k + kRightAnkle].y});
  }
  return lowest;
}

// ---------------------------------------------------------------------------------------------------
// Rendering.

enum Material { kSkin, kShirt, kTrousers, kShoes, kHair, kMaterialCount };

constexpr int kTextureSize = 256;
constexpr double kTexelsPerMetre = 200;  // 5 mm texels: about one per image pixel

// Base colours (BGR) of the materials; the textures add coloured noise around them.
constexpr float kBaseColours[kMaterialCount][3] = {
    {120, 150, 200}, {60, 150, 190}, {70, 130, 80}, {35, 35, 40}, {30, 40, 70}};
constexpr float kTextureContrast[kMaterialCount] = {18, 55, 50, 10, 20};

// Blurred colour noise around a base colour: blobs of ~2 cm, different per material and seed.
cv::Mat MakeTexture(Material material, unsigned seed) {
  cv::RNG rng(seed * 7919u + material * 104729u + 1);
  // Fine blobs at full resolution; coarse ones drawn at a quarter size and enlarged (cheaper blur).
  cv::Mat fine(kTextureSize, kTextureSize, CV_32FC3), coarse(kTextureSize / 4, kTextureSize / 4, CV_32FC3);
  rng.fill(fine, cv::RNG::NORMAL, 0, 1);
  rng.fill(coarse, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(fine, fine, cv::Size(), 1.5);
  cv::GaussianBlur(coarse, coarse, cv::Size(), 1.1);
  cv::resize(coarse, coarse, fine.size(), 0, 0, cv::INTER_CUBIC);
  auto unit_std = [](const cv::Mat& field) {
    cv::Scalar mean, std;
    cv::meanStdDev(field.reshape(1), mean, std);
    return field / std[0];
  };
  const cv::Mat mixed = unit_std(fine) + 0.5 * unit_std(coarse);
  cv::Mat texture(kTextureSize, kTextureSize, CV_8UC3);
  const float* base = kBaseColours[material];
  const float contrast = kTextureContrast[material];
  for (int y = 0; y < kTextureSize; ++y) {
    for (int x = 0; x < kTextureSize; ++x) {
      const cv::Vec3f n = mixed.at<cv::Vec3f>(y, x);
      const float luminance = (n[0] + n[1] + n[2]) / 3;
      cv::Vec3b& out = texture.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) out[c] = cv::saturate_cast<uchar>(base[c] + contrast * (0.8f * luminance + 0.25f * n[c]));
    }
  }
  return texture;
}

int Wrap(double texel) {
  const int i = static_cast<int>(std::floor(texel)) % kTextureSize;
  return i < 0 ? i + kTextureSize : i;
}

// What one pixel of a part shows: a point of its texture (metres in the part's own frame) and shading.
struct Surface {
  Material material = kSkin;
  double u_m = 0, v_m = 0;
  double shade = 1;
};

// A body part in the image: a shape test + texture mapping, its bounding box and its depth.
struct Part {
  int id = 0;
  double depth = 0;  // camera z of the part (larger = nearer): drawn in increasing order
  cv::Rect box;
  std::function<std::optional<Surface>(const cv::Point2d&)> surface;
};

cv::Point2d Perp(const cv::Point2d& v) { return {-v.y, v.x}; }
double Length(const cv::Point2d& v) { return std::hypot(v.x, v.y); }

cv::Rect BoxAround(std::initializer_list<cv::Point2d> points, double margin) {
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const cv::Point2d& p : points) {
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  }
  return cv::Rect(cv::Point(int(std::floor(x0 - margin)), int(std::floor(y0 - margin))),
                  cv::Point(int(std::ceil(x1 + margin)) + 1, int(std::ceil(y1 + margin)) + 1));
}

// How far round a cylinder a silhouette fraction s (-1..1 across) is, radians from the side facing the camera.
double AroundAngle(double s) { return std::asin(std::clamp(s, -1.0, 1.0)); }
double CylinderShade(double s) { return 0.72 + 0.28 * std::sqrt(std::max(0.0, 1 - s * s)); }

class FigureBuilder {
 public:
  FigureBuilder(const SynthCamera& camera, const Pose3D& pose, double height_m)
      : camera_(camera), pose_(pose), height_m_(height_m) {
    lateral_ = D(pose[kLeftHip] - pose[kRightHip]) + D(pose[kLeftShoulder] - pose[kRightShoulder]);
    forward_ = glm::cross(lateral_, kUp);
    forward_ = glm::length(forward_) > 1e-9 ? glm::normalize(forward_) : glm::dvec3(0, 0, 1);
    const glm::dvec3 forward_in_camera = camera_.CameraFromWorld(forward_) - camera_.CameraFromWorld(glm::dvec3(0));
    // Body turn seen by the camera: 0 when the front faces it (see AroundAngle's use).
    turn_rad_ = std::atan2(forward_in_camera.x, forward_in_camera.z);
  }

  std::vector<Part> Build() {
    const double h = height_m_;
    AddTorso(/*id=*/0);
    AddCapsule(1, D(pose_[kNeck]), D(pose_[kHead]), 0.030 * h, 0.030 * h, kSkin, 0.0);
    AddHead(2);
    int id = 3;
    for (auto [shoulder, elbow, wrist] : {std::array{kLeftShoulder, kLeftElbow, kLeftWrist},
                                          std::array{kRightShoulder, kRightElbow, kRightWrist}}) {
      const glm::dvec3 s = D(pose_[shoulder]), e = D(pose_[elbow]), w = D(pose_[wrist]);
      AddCapsule(id++, s, e, 0.034 * h, 0.027 * h, kShirt, 0.01);
      AddCapsule(id++, e, w, 0.026 * h, 0.020 * h, kShirt, 0.012);
      const glm::dvec3 along = glm::length(w - e) > 1e-9 ? glm::normalize(w - e) : -kUp;
      AddCapsule(id++, w, w + 0.07 * h * along, 0.022 * h, 0.018 * h, kSkin, 0.014);
    }
    for (auto [hip, knee, ankle] : {std::array{kLeftHip, kLeftKnee, kLeftAnkle},
                                    std::array{kRightHip, kRightKnee, kRightAnkle}}) {
      const glm::dvec3 p = D(pose_[hip]), k = D(pose_[knee]), a = D(pose_[ankle]);
      AddCapsule(id++, p, k, 0.050 * h, 0.036 * h, kTrousers, 0.005);
      AddCapsule(id++, k, a, 0.035 * h, 0.025 * h, kTrousers, 0.007);
      AddCapsule(id++, a, a + 0.10 * h * forward_ - glm::dvec3(0, 0.02 * h, 0), 0.024 * h, 0.022 * h, kShoes, 0.009);
    }
    return std::move(parts_);
  }

 private:
  double Depth(const glm::dvec3& p) const { return camera_.CameraFromWorld(p).z; }
  // Perspective: parts reaching within 20 cm of the camera (or behind it) are not drawn.
  bool InView(const glm::dvec3& p) const {
    return camera_.kind == SynthCameraKind::kOrtho || camera_.distance_m - Depth(p) > 0.2;
  }

  // A tapered capsule from a to b (world), texture along the bone and around it.
  void AddCapsule(int id, const glm::dvec3& a, const glm::dvec3& b, double radius_a_m, double radius_b_m,
                  Material material, double depth_bias_m) {
    if (!InView(a) || !InView(b)) return;
    const cv::Point2d pa = camera_.Project(a), pb = camera_.Project(b);
    const double ra = radius_a_m * camera_.PixelsPerMetreAt(a), rb = radius_b_m * camera_.PixelsPerMetreAt(b);
    const double bone_m = glm::length(b - a);
    const cv::Point2d d = pb - pa;
    const double d2 = d.dot(d);
    const double radius_m = 0.5 * (radius_a_m + radius_b_m);
    Part part;
    part.id = id;
    part.depth = 0.5 * (Depth(a) + Depth(b)) + depth_bias_m;
    part.box = BoxAround({pa, pb}, std::max(ra, rb) + 1);
    part.surface = [=](const cv::Point2d& p) -> std::optional<Surface> {
      const cv::Point2d ap = p - pa;
      const double t = d2 > 1e-9 ? ap.dot(d) / d2 : 0.0;
      const double tc = std::clamp(t, 0.0, 1.0);
      const double r = ra + (rb - ra) * tc;
      const cv::Point2d off = ap - tc * d;
      if (off.dot(off) > r * r) return std::nullopt;
      const double across = d2 > 1e-9 ? ap.dot(Perp(d)) / std::sqrt(d2) : off.x;
      const double s = across / std::max(r, 1e-6);
      return Surface{material, t * bone_m, AroundAngle(s) * radius_m, CylinderShade(s)};
    };
    parts_.push_back(std::move(part));
  }

  // The torso: a panel from the hips to the shoulders, as wide as an elliptic cylinder seen at this turn.
  void AddTorso(int id) {
    const double h = height_m_;
    const glm::dvec3 hips = 0.5 * D(pose_[kLeftHip] + pose_[kRightHip]);
    const glm::dvec3 shoulders = 0.5 * D(pose_[kLeftShoulder] + pose_[kRightShoulder]);
    if (!InView(hips) || !InView(shoulders)) return;
    const cv::Point2d o = camera_.Project(hips), top = camera_.Project(shoulders);
    cv::Point2d up = top - o;
    if (Length(up) < 1e-6) up = {0, -1};
    const double up2 = up.dot(up);
    cv::Point2d side = Perp(up) / Length(up);
    const cv::Point2d left_in_image = camera_.Project(hips + lateral_) - o;
    if (side.dot(left_in_image) < 0) side = -side;
    const double in_plane = std::clamp(std::cos(turn_rad_), -1.0, 1.0);
    const double depth_half_m = 0.075 * h;
    const auto half_width_px = [&](double lateral_half_m, const glm::dvec3& at) {
      return camera_.PixelsPerMetreAt(at) *
             std::hypot(lateral_half_m * in_plane, depth_half_m * std::sqrt(1 - in_plane * in_plane));
    };
    const double hip_px = half_width_px(0.62 * anth::kHipWidth * h, hips);
    const double shoulder_px = half_width_px(0.95 * anth::kShoulderHalfWidth * h, shoulders);
    const double torso_m = glm::length(shoulders - hips);
    const double turn = turn_rad_;
    Part part;
    part.id = id;
    part.depth = 0.5 * (Depth(hips) + Depth(shoulders));
    const double margin = std::max(hip_px, shoulder_px) + 0.15 * Length(up) + 2;
    part.box = BoxAround({o, top}, margin);
    part.surface = [=](const cv::Point2d& p) -> std::optional<Surface> {
      const cv::Point2d op = p - o;
      const double a = op.dot(up) / up2;
      if (a < -0.14 || a > 1.06) return std::nullopt;
      const double w = hip_px + (shoulder_px - hip_px) * std::clamp(a, 0.0, 1.0);
      const double s = op.dot(side) / w;
      if (std::abs(s) > 1) return std::nullopt;
      return Surface{kShirt, (AroundAngle(s) - turn) * 0.16 * h, a * torso_m, CylinderShade(s)};
    };
    parts_.push_back(std::move(part));
  }

  // An ellipse head: hair all round, a face (skin, eyes, mouth) on the side that faces forward.
  void AddHead(int id) {
    const double h = height_m_;
    const glm::dvec3 centre = D(pose_[kHead]);
    if (!InView(centre)) return;
    const cv::Point2d c = camera_.Project(centre);
    cv::Point2d up = c - camera_.Project(D(pose_[kNeck]));
    up = Length(up) > 1e-6 ? up / Length(up) : cv::Point2d(0, -1);
    const cv::Point2d side = -Perp(up);  // image right when the head is upright
    const double ppm = camera_.PixelsPerMetreAt(centre);
    const double half_height_px = 0.068 * h * ppm, half_width_px = 0.05 * h * ppm;
    const double turn = turn_rad_;
    Part part;
    part.id = id;
    part.depth = Depth(centre) + 0.05;
    part.box = BoxAround({c}, half_height_px + 2);
    part.surface = [=](const cv::Point2d& p) -> std::optional<Surface> {
      const double x = (p - c).dot(side) / half_width_px, y = (p - c).dot(up) / half_height_px;
      const double r2 = x * x + y * y;
      if (r2 > 1) return std::nullopt;
      // Angle round the head from its front: the image column x shows sin(angle + turn).
      const double around = AroundAngle(x / std::sqrt(std::max(1e-9, 1 - y * y))) - turn;
      const double front = std::cos(around);
      Material material = kHair;
      if (y < 0.4 && front > 0.25) {
        material = kSkin;
        const bool eye = std::abs(y - 0.08) < 0.1 && std::abs(std::abs(around) - 0.45) < 0.16;
        const bool mouth = std::abs(y + 0.45) < 0.06 && std::abs(around) < 0.3;
        if (eye || mouth) material = kShoes;
      }
      return Surface{material, around * 0.05 * h, y * 0.068 * h, 0.75 + 0.25 * std::sqrt(1 - r2)};
    };
    parts_.push_back(std::move(part));
  }

  const SynthCamera& camera_;
  const Pose3D& pose_;
  double height_m_;
  glm::dvec3 lateral_, forward_;
  double turn_rad_ = 0;
  std::vector<Part> parts_;
};

void AddSensorNoise(double sigma, uint64_t seed, cv::Mat* bgr) {
  if (sigma <= 0) return;
  // Reused between frames: allocating (and page-faulting) a fresh float frame each time costs more than the noise.
  thread_local cv::Mat noise;
  noise.create(bgr->size(), CV_32FC(bgr->channels()));
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, sigma);
  cv::add(*bgr, noise, *bgr, cv::noArray(), bgr->depth());
}

uint64_t NoiseSeed(unsigned seed, int frame) { return uint64_t(seed) * 1000003u + uint64_t(frame) + 17u; }

}  // namespace

// ---------------------------------------------------------------------------------------------------

Status SynthOptions::Check() const {
  auto usage = [](std::string message) -> Status { return MakeError(ErrorKind::kUsage, std::move(message)); };
  if (width_px < 64 || height_px < 64 || width_px > 8192 || height_px > 8192) return usage("--size must be 64x64 to 8192x8192");
  if (width_px % 2 || height_px % 2) return usage("--size must have even width and height (video codecs need it)");
  if (!(subject_height_m >= 0.5 && subject_height_m <= 2.6)) return usage("--subject-height must be 0.5-2.6 m");
  if (camera == SynthCameraKind::kPerspective && !(distance_m >= 1.5 * subject_height_m && distance_m < 1000)) {
    return usage(fmt::format("--distance must be at least {:.2f} m (1.5 x the subject's height)", 1.5 * subject_height_m));
  }
  if (!std::isfinite(yaw_deg)) return usage("--yaw must be a number of degrees");
  if (!(noise_sigma >= 0 && noise_sigma <= 64)) return usage("--noise must be 0-64 levels");
  if (!(arm_angle_deg >= 0 && arm_angle_deg <= 180)) return usage("--arm-angle must be 0-180 degrees");
  if (hold_frames < 0 || blend_frames < 0) return usage("--hold and --blend must not be negative");
  if (auto status = CheckFpsOption(fps); !status) return status;
  if (max_frames < 0) return usage("--frames must not be negative");
  if (skip_frames < -1) return usage("--skip must be -1 (auto) or more");
  if (!(figure_fill > 0.1 && figure_fill <= 1)) return usage("figure fill must be 0.1-1 of the image height");
  return {};
}

glm::dvec3 SynthCamera::CameraFromWorld(const glm::dvec3& p) const {
  // The camera sits at yaw round the subject, so world points turn by -yaw about Y.
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const glm::dvec3 q(p.x, p.y - pivot_height_m, p.z);
  return {c * q.x - s * q.z, q.y, s * q.x + c * q.z};
}

double SynthCamera::PixelsPerMetreAt(const glm::dvec3& p) const {
  if (kind == SynthCameraKind::kOrtho) return pixels_per_metre;
  const double depth_m = std::max(distance_m - CameraFromWorld(p).z, 1e-3);
  return pixels_per_metre * distance_m / depth_m;
}

cv::Point2d SynthCamera::Project(const glm::dvec3& p) const {
  const glm::dvec3 q = CameraFromWorld(p);
  const double ppm = PixelsPerMetreAt(p);
  return {centre_px.x + ppm * q.x, centre_px.y - ppm * q.y};
}

SynthCamera MakeSynthCamera(const SynthOptions& options) {
  SynthCamera camera;
  camera.kind = options.camera;
  camera.yaw_rad = glm::radians(options.yaw_deg);
  camera.distance_m = options.distance_m;
  camera.pixels_per_metre = options.figure_fill * options.height_px / options.subject_height_m;
  camera.pivot_height_m = 0.5 * options.subject_height_m;
  camera.centre_px = {0.5 * options.width_px, 0.5 * options.height_px};
  return camera;
}

int LeadingReferenceFrames(const Take& mocap) {
  const Animation& a = mocap.animation;
  constexpr int kCompared = 10;  // steps after the first that real motion continues smoothly into
  if (a.frame_count < 3) return 0;
  double lowest_m = 0, highest_m = 0;  // the rest pose's vertical extent: any rig, Y up
  for (const glm::vec3& p : RestJointPositions(mocap.skeleton)) {
    lowest_m = std::min(lowest_m, double(p.y));
    highest_m = std::max(highest_m, double(p.y));
  }
  const double height_m = highest_m - lowest_m;
  const int last = std::min(a.frame_count - 1, kCompared + 1);
  std::vector<std::vector<glm::vec3>> positions;
  for (int f = 0; f <= last; ++f) positions.push_back(FramePositions(mocap.skeleton, a, f));
  for (size_t j = 0; j < positions[0].size(); ++j) {
    const double first_m = glm::length(D(positions[1][j] - positions[0][j]));
    double next_m = 0;
    for (int f = 1; f < last; ++f) next_m = std::max(next_m, double(glm::length(D(positions[f + 1][j] - positions[f][j]))));
    if (first_m > 0.06 * height_m && first_m > 4 * next_m) return 1;
  }
  return 0;
}

namespace {

// The animation without its first `frames` (0 <= frames < frame_count) frames.
Animation DropLeadingFrames(Animation a, int frames, int joints) {
  a.frame_count -= frames;
  a.root_translations_m.erase(a.root_translations_m.begin(), a.root_translations_m.begin() + frames);
  a.local_rotations.erase(a.local_rotations.begin(), a.local_rotations.begin() + static_cast<ptrdiff_t>(frames) * joints);
  if (!a.local_translations_m.empty()) {
    a.local_translations_m.erase(a.local_translations_m.begin(),
                                 a.local_translations_m.begin() + static_cast<ptrdiff_t>(frames) * joints);
  }
  return a;
}

}  // namespace

Expected<Take> MakeSynthTake(const Take& mocap, const SynthOptions& options) {
  if (auto status = options.Check(); !status) return std::unexpected(status.error());
  if (mocap.animation.frame_count == 0) return MakeError(ErrorKind::kInput, "the mocap has no frames");
  // Dropped before retargeting, whose rotations follow on from the frame before (hinge axes, hemispheres).
  const int skip = options.skip_frames >= 0 ? options.skip_frames : LeadingReferenceFrames(mocap);
  if (skip >= mocap.animation.frame_count) {
    return MakeError(ErrorKind::kUsage, fmt::format("--skip {} leaves none of the mocap's {} frames", skip,
                                                    mocap.animation.frame_count));
  }
  Take trimmed = mocap;
  trimmed.animation = DropLeadingFrames(mocap.animation, skip, mocap.skeleton.JointCount());
  Expected<Take> source = body::IsBodyModel(trimmed.skeleton) ? Expected<Take>(std::move(trimmed)) : RetargetToBodyModel(trimmed);
  if (!source) return std::unexpected(source.error());
  Take take;
  take.subject_height_m = options.subject_height_m;
  take.skeleton = source->skeleton;
  const float scale = static_cast<float>(options.subject_height_m / RestHeight(source->skeleton));
  for (auto& o : take.skeleton.rest_offsets_m) o *= scale;
  for (auto& e : take.skeleton.end_sites_m) {
    if (e) *e *= scale;
  }
  Symmetrize(&take.skeleton);

  // The mocap turned to face +Z at its first frame, scaled, at the output rate.
  Animation motion = source->animation;
  motion.local_translations_m.clear();  // the body model's bones are rigid
  const glm::dvec3 forward = BodyForward(FramePositions(source->skeleton, motion, 0));
  const glm::quat turn = glm::angleAxis(static_cast<float>(-std::atan2(forward.x, forward.z)), glm::vec3(0, 1, 0));
  for (int f = 0; f < motion.frame_count; ++f) {
    motion.root_translations_m[f] = scale * (turn * motion.root_translations_m[f]);
    glm::quat& root = motion.local_rotations[static_cast<size_t>(f) * kJointCount];
    root = glm::normalize(turn * root);
  }
  motion = Resample(motion, kJointCount, options.fps);
  // Abdomen at x = z = 0 in the first frame; the lowest ankle of the clip at standing ankle height.
  const double ankle_height_m = anth::kAnkle * options.subject_height_m;
  {
    const std::vector<glm::vec3> positions = AllJointPositions(take.skeleton, motion);
    const glm::vec3 shift(-positions[kAbdomen].x, static_cast<float>(ankle_height_m) - LowestAnkle(positions),
                          -positions[kAbdomen].z);
    for (glm::vec3& t : motion.root_translations_m) t += shift;
  }

  // The start pose, standing on the floor at the origin.
  const std::vector<glm::quat> hold = HoldRotations(options.arm_angle_deg);
  glm::vec3 hold_root(0, take.skeleton.rest_offsets_m[kAbdomen].y, 0);
  {
    Animation still;
    still.frame_count = 1;
    still.root_translations_m = {hold_root};
    still.local_rotations = hold;
    hold_root.y += static_cast<float>(ankle_height_m) - LowestAnkle(AllJointPositions(take.skeleton, still));
  }

  Animation& out = take.animation;
  out.fps = options.fps;
  auto append = [&](const glm::vec3& root, auto rotation_of) {
    out.root_translations_m.push_back(root);
    for (int j = 0; j < kJointCount; ++j) out.local_rotations.push_back(rotation_of(j));
    ++out.frame_count;
  };
  for (int f = 0; f < options.hold_frames; ++f) append(hold_root, [&](int j) { return hold[j]; });
  for (int f = 0; f < options.blend_frames; ++f) {
    const double x = (f + 1.0) / (options.blend_frames + 1.0);
    const float w = static_cast<float>(x * x * (3 - 2 * x));  // smoothstep: no velocity jump at either end
    append(glm::mix(hold_root, motion.root_translations_m[0], w),
           [&](int j) { return ShortSlerp(hold[j], motion.local_rotations[j], w); });
  }
  for (int f = 0; f < motion.frame_count; ++f) {
    append(motion.root_translations_m[f], [&](int j) { return motion.Rotation(f, j, kJointCount); });
  }
  if (options.max_frames > 0 && out.frame_count > options.max_frames) {
    out.frame_count = options.max_frames;
    out.root_translations_m.resize(out.frame_count);
    out.local_rotations.resize(static_cast<size_t>(out.frame_count) * kJointCount);
  }
  if (auto status = take.Validate(); !status) return std::unexpected(status.error());
  return take;
}

cv::Mat MakeRoomBackground(const SynthOptions& options) {
  const int w = options.width_px, h = options.height_px;
  cv::RNG rng(options.seed * 2654435761u + 3);
  cv::Mat room(h, w, CV_8UC3, cv::Scalar(205, 215, 200));
  const int horizon = static_cast<int>(0.63 * h);
  cv::rectangle(room, cv::Rect(0, horizon, w, h - horizon), cv::Scalar(125, 140, 110), cv::FILLED);
  const cv::Point vanishing(w / 2, static_cast<int>(0.25 * h));
  for (int k = -12; k <= 12; ++k) {
    // Floor boards converging to a vanishing point above the floor line.
    const cv::Point bottom(w / 2 + k * w / 8, h);
    const double t = double(horizon - vanishing.y) / (bottom.y - vanishing.y);
    const cv::Point top(int(vanishing.x + t * (bottom.x - vanishing.x)), horizon);
    cv::line(room, top, bottom, cv::Scalar(95, 110, 85), 1, cv::LINE_AA);
  }
  cv::line(room, {0, horizon}, {w, horizon}, cv::Scalar(80, 95, 75), 2, cv::LINE_AA);
  auto colour = [&] { return cv::Scalar(rng.uniform(0, 256), rng.uniform(0, 256), rng.uniform(0, 256)); };
  for (int k = 0; k < 6; ++k) {
    const int rw = rng.uniform(w / 20, w / 5), rh = rng.uniform(h / 20, h / 4);
    const cv::Point corner(rng.uniform(0, w - rw), rng.uniform(0, horizon));
    cv::rectangle(room, cv::Rect(corner, cv::Size(rw, rh)), colour(), cv::FILLED);
  }
  for (int k = 0; k < 24; ++k) {
    cv::circle(room, {rng.uniform(0, w), rng.uniform(0, h)}, rng.uniform(h / 80 + 1, h / 20 + 2), colour(), cv::FILLED,
               cv::LINE_AA);
  }
  // A little static plaster texture so the wall is not flat.
  cv::Mat grain(h, w, CV_32FC3);
  rng.fill(grain, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(grain, grain, cv::Size(), 2.0);
  cv::Mat room_f;
  room.convertTo(room_f, CV_32FC3);
  room_f += grain * 25.0;
  room_f.convertTo(room, CV_8UC3);
  return room;
}

SynthRenderer::SynthRenderer(const SynthOptions& options, cv::Mat background_bgr)
    : options_(options), camera_(MakeSynthCamera(options)), background_bgr_(std::move(background_bgr)) {
  for (int m = 0; m < kMaterialCount; ++m) textures_.push_back(MakeTexture(static_cast<Material>(m), options.seed));
}

void SynthRenderer::Render(const Pose3D& pose, int frame_index, SynthFrame* frame) const {
  frame->index = frame_index;
  frame->joints_in_world_m = pose;
  for (int j = 0; j < kJointCount; ++j) frame->joints_in_image_px[j] = camera_.Project(D(pose[j]));
  background_bgr_.copyTo(frame->image_bgr);
  frame->part_ids.create(background_bgr_.size(), CV_8U);
  frame->part_ids.setTo(0);

  std::vector<Part> parts = FigureBuilder(camera_, pose, options_.subject_height_m).Build();
  std::stable_sort(parts.begin(), parts.end(), [](const Part& a, const Part& b) { return a.depth < b.depth; });
  const cv::Rect image_rect(0, 0, frame->image_bgr.cols, frame->image_bgr.rows);
  for (const Part& part : parts) {
    const cv::Rect box = part.box & image_rect;
    // Texture origin per part, so neighbouring parts do not show the same blobs.
    const double offset = 97.0 * part.id;
    for (int y = box.y; y < box.y + box.height; ++y) {
      cv::Vec3b* pixel = frame->image_bgr.ptr<cv::Vec3b>(y);
      uchar* id = frame->part_ids.ptr<uchar>(y);
      for (int x = box.x; x < box.x + box.width; ++x) {
        const std::optional<Surface> surface = part.surface(cv::Point2d(x, y));
        if (!surface) continue;
        const cv::Vec3b texel = textures_[surface->material].at<cv::Vec3b>(
            Wrap(surface->v_m * kTexelsPerMetre + offset), Wrap(surface->u_m * kTexelsPerMetre + 2 * offset));
        for (int c = 0; c < 3; ++c) pixel[x][c] = cv::saturate_cast<uchar>(texel[c] * surface->shade);
        id[x] = static_cast<uchar>(1 + part.id);
      }
    }
  }
  AddSensorNoise(options_.noise_sigma, NoiseSeed(options_.seed, frame_index), &frame->image_bgr);
}

cv::Mat SynthRenderer::BackgroundPlate() const {
  cv::Mat plate = background_bgr_.clone();
  AddSensorNoise(options_.noise_sigma, NoiseSeed(options_.seed, -1) + (1u << 30), &plate);
  return plate;
}

Status RenderSynthTake(const Take& take, const SynthRenderer& renderer, const SynthFrameSink& sink) {
  if (!body::IsBodyModel(take.skeleton)) return MakeError(ErrorKind::kInternal, "synth: the take is not the body model");
  WorldPose world;
  ForwardKinematicsJob fk{&take.skeleton, &take.animation, 0, &world};
  SynthFrame frame;
  Pose3D pose;
  for (int f = 0; f < take.animation.frame_count; ++f) {
    fk.frame = f;
    if (!fk.Run()) return MakeError(ErrorKind::kInternal, "synth: forward kinematics failed");
    std::copy_n(world.joint_in_world_m.begin(), kJointCount, pose.begin());
    renderer.Render(pose, f, &frame);
    if (auto status = sink(frame); !status) return status;
  }
  return {};
}

SynthTruth MakeSynthTruthHeader(const SynthOptions& options, const SynthCamera& camera) {
  SynthTruth truth;
  truth.fps = options.fps;
  truth.width_px = options.width_px;
  truth.height_px = options.height_px;
  truth.camera = options.camera == SynthCameraKind::kOrtho ? "ortho" : "persp";
  truth.pixels_per_metre = camera.pixels_per_metre;
  truth.subject_height_m = options.subject_height_m;
  truth.start_frames = options.hold_frames;
  truth.lead_in_frames = 0;
  return truth;
}

namespace {
double Round(double value, double step) { return std::round(value / step) * step; }
}  // namespace

Status WriteSynthTruth(const SynthTruth& truth, std::ostream& out) {
  using nlohmann::json;
  json doc;
  doc["fps"] = truth.fps;
  doc["width"] = truth.width_px;
  doc["height"] = truth.height_px;
  doc["camera"] = truth.camera;
  doc["pixels_per_metre"] = truth.pixels_per_metre;
  doc["subject_height_m"] = truth.subject_height_m;
  json names = json::array();
  for (std::string_view name : kFileNames) names.push_back(std::string(name));
  doc["joints"] = std::move(names);
  doc["start_frames"] = truth.start_frames;
  doc["lead_in_frames"] = truth.lead_in_frames;
  json frames = json::array();
  for (size_t f = 0; f < truth.joints_in_world_m.size(); ++f) {
    json image = json::array(), world = json::array();
    for (int j = 0; j < kJointCount; ++j) {
      const cv::Point2d& p = truth.joints_in_image_px[f][j];
      const glm::vec3& w = truth.joints_in_world_m[f][j];
      image.push_back({Round(p.x, 1e-3), Round(p.y, 1e-3)});
      world.push_back({Round(w.x, 1e-5), Round(w.y, 1e-5), Round(w.z, 1e-5)});
    }
    frames.push_back({{"2d", std::move(image)}, {"3d", std::move(world)}});
  }
  doc["frames"] = std::move(frames);
  out << doc.dump() << '\n';
  if (!out) return MakeError(ErrorKind::kOutput, "truth file: write failed");
  return {};
}

Expected<SynthTruth> ReadSynthTruth(std::istream& in) {
  using nlohmann::json;
  const json doc = json::parse(in, nullptr, /*allow_exceptions=*/false);
  auto bad = [](const std::string& what) { return MakeError(ErrorKind::kInput, "truth file: " + what); };
  if (doc.is_discarded() || !doc.is_object()) return bad("not valid JSON");
  for (const char* key : {"fps", "width", "height", "frames"}) {
    if (!doc.contains(key)) return bad(fmt::format("no \"{}\"", key));
  }
  if (!doc["width"].is_number_integer() || !doc["height"].is_number_integer() || !doc["frames"].is_array()) {
    return bad("\"width\", \"height\" must be integers and \"frames\" an array");
  }
  SynthTruth truth;
  truth.fps = doc["fps"].is_number() ? doc["fps"].get<double>() : 0;
  truth.width_px = doc["width"].get<int>();
  truth.height_px = doc["height"].get<int>();
  truth.camera = doc.value("camera", "ortho");
  truth.pixels_per_metre = doc.value("pixels_per_metre", 0.0);
  truth.subject_height_m = doc.value("subject_height_m", 1.75);
  truth.start_frames = doc.value("start_frames", 0);
  truth.lead_in_frames = doc.value("lead_in_frames", 0);
  if (doc.contains("joints")) {
    const json& names = doc["joints"];
    if (!names.is_array() || names.size() != kJointCount) return bad("\"joints\" must list the 16 body-model joints");
    for (int j = 0; j < kJointCount; ++j) {
      if (!names[j].is_string() || names[j].get<std::string>() != kFileNames[j]) {
        return bad(fmt::format("joint {} should be '{}'", j, kFileNames[j]));
      }
    }
  }
  auto is_point = [](const json& p, size_t dims) {
    if (!p.is_array() || p.size() != dims) return false;
    for (const json& v : p) {
      if (!v.is_number()) return false;
    }
    return true;
  };
  for (size_t f = 0; f < doc["frames"].size(); ++f) {
    const json& frame = doc["frames"][f];
    if (!frame.is_object() || !frame.contains("2d") || !frame.contains("3d") || !frame["2d"].is_array() ||
        !frame["3d"].is_array() || frame["2d"].size() != kJointCount || frame["3d"].size() != kJointCount) {
      return bad(fmt::format("frame {}: needs \"2d\" and \"3d\" of 16 joints", f));
    }
    std::array<cv::Point2d, kJointCount> image;
    Pose3D world;
    for (int j = 0; j < kJointCount; ++j) {
      const json& p = frame["2d"][j];
      const json& w = frame["3d"][j];
      if (!is_point(p, 2) || !is_point(w, 3)) return bad(fmt::format("frame {}: joint {} is not a point", f, j));
      image[j] = {p[0].get<double>(), p[1].get<double>()};
      world[j] = {w[0].get<float>(), w[1].get<float>(), w[2].get<float>()};
    }
    truth.joints_in_image_px.push_back(image);
    truth.joints_in_world_m.push_back(world);
  }
  return truth;
}

}  // namespace vid2rig
