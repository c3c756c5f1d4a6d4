#include "converter/eval.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "exporters/bvh.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"

namespace vid2rig {
namespace {

using namespace body;
constexpr int kTracked = static_cast<int>(kTrackedJoints.size());
// Positions of the hips within kTrackedJoints (score.py's li, ri).
constexpr int kTrackedLeftHip = 8, kTrackedRightHip = 11;
static_assert(kTrackedJoints[kTrackedLeftHip] == kLeftHip && kTrackedJoints[kTrackedRightHip] == kRightHip);

glm::dvec3 D(const glm::vec3& v) { return glm::dvec3(v); }

std::array<glm::dvec3, kTracked> Tracked(const Pose3D& pose) {
  std::array<glm::dvec3, kTracked> out;
  for (int k = 0; k < kTracked; ++k) out[k] = D(pose[kTrackedJoints[k]]);
  return out;
}

std::array<glm::dvec3, kTracked> HipCentred(std::array<glm::dvec3, kTracked> p) {
  const glm::dvec3 centre = 0.5 * (p[kTrackedLeftHip] + p[kTrackedRightHip]);
  for (glm::dvec3& q : p) q -= centre;
  return p;
}

double Mean(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  return values.empty() ? 0 : sum / values.size();
}

// numpy.percentile's default (linear interpolation between closest ranks).
double Percentile(std::vector<double> values, double percent) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double rank = percent / 100 * (values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (rank - lo) * (values[hi] - values[lo]);
}

double PopulationStd(const std::vector<double>& values) {
  const double mean = Mean(values);
  double sum = 0;
  for (double v : values) sum += (v - mean) * (v - mean);
  return values.empty() ? 0 : std::sqrt(sum / values.size());
}

void Score3D(const SynthTruth& truth, const EvalResult& result, int frames, EvalReport* report) {
  std::vector<double> centred_errors, aligned_errors;
  std::array<std::vector<double>, kTracked> per_joint;
  std::array<std::vector<double>, kJointCount> bone_lengths;
  for (int f = 0; f < frames; ++f) {
    const Pose3D& result_pose = result.joints_in_world_m[f];
    const auto g = Tracked(truth.joints_in_world_m[f]), p = Tracked(result_pose);
    const auto gc = HipCentred(g), pc = HipCentred(p);
    const std::vector<glm::dvec3> aligned = ProcrustesAligned(p, g);
    for (int k = 0; k < kTracked; ++k) {
      const double e = glm::length(gc[k] - pc[k]);
      centred_errors.push_back(e);
      per_joint[k].push_back(e);
      aligned_errors.push_back(glm::length(aligned[k] - g[k]));
    }
    report->root_abs_z_max_m = std::max(report->root_abs_z_max_m, std::abs(double(result_pose[kAbdomen].z)));
    for (int j = 1; j < kJointCount; ++j) bone_lengths[j].push_back(glm::length(D(result_pose[j] - result_pose[kParents[j]])));
  }
  report->mpjpe_mm = 1000 * Mean(centred_errors);
  report->pa_mpjpe_mm = 1000 * Mean(aligned_errors);
  for (int k = 0; k < kTracked; ++k) report->mpjpe_mm_per_joint[k] = 1000 * Mean(per_joint[k]);
  for (int j = 1; j < kJointCount; ++j) {
    report->bone_length_std_mm[j] = 1000 * PopulationStd(bone_lengths[j]);
    report->bone_length_std_mm_max = std::max(report->bone_length_std_mm_max, report->bone_length_std_mm[j]);
  }
}

void Score2D(const SynthTruth& truth, const EvalResult& result, int frames, EvalReport* report) {
  const double image_size_px = std::max(truth.width_px, truth.height_px);
  std::vector<double> all;
  int within = 0;
  for (int f = 0; f < frames; ++f) {
    double frame_max = 0;
    for (int k = 0; k < kTracked; ++k) {
      const int j = kTrackedJoints[k];
      const cv::Point2d d = truth.joints_in_image_px[f][j] - result.joints_in_image_px[f][j];
      const double e = 100 * std::hypot(d.x, d.y) / image_size_px;
      all.push_back(e);
      within += e < 2.0 ? 1 : 0;
      frame_max = std::max(frame_max, e);
      report->err2d_max_pct_per_joint[k] = std::max(report->err2d_max_pct_per_joint[k], e);
      if (f % 50 == 0) report->err2d_max_pct_per_joint_every50[k] = std::max(report->err2d_max_pct_per_joint_every50[k], e);
    }
    report->err2d_max_pct = std::max(report->err2d_max_pct, frame_max);
    if (f % 50 == 0) report->err2d_max_pct_every50 = std::max(report->err2d_max_pct_every50, frame_max);
    if (f == 0) report->err2d_first_frame_max_pct = frame_max;
  }
  report->err2d_mean_pct = Mean(all);
  report->err2d_p95_pct = Percentile(all, 95);
  report->pck2 = all.empty() ? 0 : double(within) / all.size();
}

std::string TrackedName(int k) { return std::string(kFileNames[kTrackedJoints[k]]); }

// Python's round(x, digits) for the values we print (ties are measure-zero for measured data).
double RoundTo(double value, int digits) {
  const double scale = std::pow(10.0, digits);
  return std::round(value * scale) / scale;
}

}  // namespace

std::vector<glm::dvec3> ProcrustesAligned(std::span<const glm::dvec3> x, std::span<const glm::dvec3> y) {
  const size_t n = x.size();
  glm::dvec3 mx(0), my(0);
  for (size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= double(n), my /= double(n);
  double nx = 0, ny = 0;
  for (size_t i = 0; i < n; ++i) nx += glm::dot(x[i] - mx, x[i] - mx), ny += glm::dot(y[i] - my, y[i] - my);
  nx = std::sqrt(nx), ny = std::sqrt(ny);
  std::vector<glm::dvec3> out(x.begin(), x.end());
  if (nx < 1e-9) return out;
  // M = X0ᵀ Y0 / (|X0| |Y0|) = U S Vᵀ; R = U diag(1, 1, d) Vᵀ without reflection; points are rows (x R).
  cv::Matx33d m = cv::Matx33d::zeros();
  for (size_t i = 0; i < n; ++i) {
    const glm::dvec3 a = x[i] - mx, b = y[i] - my;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m(r, c) += a[r] * b[c];
    }
  }
  m *= 1.0 / (nx * ny);
  cv::Mat w, u, vt;
  cv::SVD::compute(cv::Mat(m), w, u, vt);
  const cv::Matx33d U(u), Vt(vt);
  const double d = cv::determinant(U * Vt) < 0 ? -1 : 1;
  const cv::Matx33d R = U * cv::Matx33d::diag({1, 1, d}) * Vt;
  const double s = (w.at<double>(0) + w.at<double>(1) + d * w.at<double>(2)) * ny / nx;
  for (size_t i = 0; i < n; ++i) {
    const glm::dvec3 a = x[i] - mx;
    glm::dvec3 rotated(0);
    for (int c = 0; c < 3; ++c) rotated[c] = a.x * R(0, c) + a.y * R(1, c) + a.z * R(2, c);
    out[i] = s * rotated + my;
  }
  return out;
}

EvalResult WithFlatDepth(EvalResult result) {
  for (Pose3D& pose : result.joints_in_world_m) {
    for (glm::vec3& joint_in_world_m : pose) joint_in_world_m.z = 0;
  }
  return result;
}

Expected<EvalReport> Evaluate(const SynthTruth& truth, const EvalResult& result) {
  if (truth.joints_in_world_m.empty()) return MakeError(ErrorKind::kInput, "the truth has no frames");
  if (result.joints_in_world_m.empty()) return MakeError(ErrorKind::kInput, "the result has no frames");
  EvalReport report;
  report.frames_truth = static_cast<int>(truth.joints_in_world_m.size());
  report.frames_result = static_cast<int>(result.joints_in_world_m.size());
  report.result_fps = result.fps;
  const int frames = std::min(report.frames_truth, report.frames_result);
  report.has_3d = true;
  Score3D(truth, result, frames, &report);
  if (!result.joints_in_image_px.empty()) {
    if (truth.width_px <= 0 || truth.height_px <= 0) return MakeError(ErrorKind::kInput, "the truth has no image size");
    report.has_2d = true;
    Score2D(truth, result, std::min<int>(frames, result.joints_in_image_px.size()), &report);
  }
  return report;
}

std::string EvalReportJson(const EvalReport& r) {
  nlohmann::ordered_json doc;
  doc["frames_truth"] = r.frames_truth;
  doc["frames_bvh"] = r.frames_result;
  doc["missing_joints"] = nlohmann::json::array();
  doc["bvh_fps"] = r.result_fps > 0 ? nlohmann::json(RoundTo(r.result_fps, 3)) : nlohmann::json();
  doc["mpjpe_mm"] = RoundTo(r.mpjpe_mm, 1);
  doc["pa_mpjpe_mm"] = RoundTo(r.pa_mpjpe_mm, 1);
  nlohmann::ordered_json per_joint, bones;
  for (int k = 0; k < kTracked; ++k) per_joint[TrackedName(k)] = RoundTo(r.mpjpe_mm_per_joint[k], 1);
  doc["mpjpe_mm_per_joint"] = per_joint;
  doc["root_abs_z_max_m"] = RoundTo(r.root_abs_z_max_m, 6);
  for (int j = 1; j < kJointCount; ++j) bones[std::string(kFileNames[j])] = RoundTo(r.bone_length_std_mm[j], 3);
  doc["bone_length_std_mm"] = bones;
  doc["bone_length_std_mm_max"] = RoundTo(r.bone_length_std_mm_max, 3);
  if (r.has_2d) {
    doc["err2d_mean_pct"] = RoundTo(r.err2d_mean_pct, 2);
    doc["err2d_p95_pct"] = RoundTo(r.err2d_p95_pct, 2);
    doc["err2d_max_pct_every50"] = RoundTo(r.err2d_max_pct_every50, 2);
    doc["err2d_first_frame_max_pct"] = RoundTo(r.err2d_first_frame_max_pct, 2);
    doc["pck2pct"] = RoundTo(r.pck2, 3);
    nlohmann::ordered_json every50, all;
    for (int k = 0; k < kTracked; ++k) {
      every50[TrackedName(k)] = RoundTo(r.err2d_max_pct_per_joint_every50[k], 2);
      all[TrackedName(k)] = RoundTo(r.err2d_max_pct_per_joint[k], 2);
    }
    doc["err2d_max_pct_per_joint_every50"] = every50;
    doc["err2d_max_pct"] = RoundTo(r.err2d_max_pct, 2);
    doc["err2d_max_pct_per_joint"] = all;
  }
  return doc.dump();
}

std::string EvalReportTable(const EvalReport& r) {
  std::string text = fmt::format("frames: truth {}, result {}{}\n", r.frames_truth, r.frames_result,
                                 r.result_fps > 0 ? fmt::format(" at {:.3g} fps", r.result_fps) : "");
  text += fmt::format("3D  MPJPE (hip-centred) {:.1f} mm   PA-MPJPE {:.1f} mm   |root z| max {:.4f} m   "
                      "bone length std max {:.2f} mm\n",
                      r.mpjpe_mm, r.pa_mpjpe_mm, r.root_abs_z_max_m, r.bone_length_std_mm_max);
  if (r.has_2d) {
    text += fmt::format("2D  error rate |J-J'|/max(W,H): mean {:.2f} %  p95 {:.2f} %  max {:.2f} %  "
                        "max every 50th frame {:.2f} %  first frame {:.2f} %  PCK@2% {:.1f} %\n",
                        r.err2d_mean_pct, r.err2d_p95_pct, r.err2d_max_pct, r.err2d_max_pct_every50,
                        r.err2d_first_frame_max_pct, 100 * r.pck2);
  }
  text += fmt::format("{:<16}{:>12}{:>16}{:>16}{:>16}\n", "joint", "MPJPE mm", "2D max/50 %", "2D max %", "bone std mm");
  for (int k = 0; k < kTracked; ++k) {
    const int j = kTrackedJoints[k];
    text += fmt::format("{:<16}{:>12.1f}{:>16}{:>16}{:>16.2f}\n", TrackedName(k), r.mpjpe_mm_per_joint[k],
                        r.has_2d ? fmt::format("{:.2f}", r.err2d_max_pct_per_joint_every50[k]) : "-",
                        r.has_2d ? fmt::format("{:.2f}", r.err2d_max_pct_per_joint[k]) : "-", r.bone_length_std_mm[j]);
  }
  return text;
}

Expected<EvalResult> ReadBvhResult(std::istream& in) {
  Expected<Take> take = ReadBvh(in, ImportOptions{});
  if (!take) return std::unexpected(take.error());
  const Skeleton& skeleton = take->skeleton;
  std::array<int, kJointCount> index{};
  std::string missing;
  for (int j = 0; j < kJointCount; ++j) {
    index[j] = skeleton.Find(kNodeNames[j]);
    if (index[j] < 0) missing += (missing.empty() ? "" : ", ") + std::string(kNodeNames[j]);
  }
  if (!missing.empty()) return MakeError(ErrorKind::kInput, "BVH lacks body-model joints: " + missing);
  const std::vector<glm::vec3> positions = AllJointPositions(skeleton, take->animation);
  EvalResult result;
  result.fps = take->animation.fps;
  const size_t joints = skeleton.JointCount();
  for (int f = 0; f < take->animation.frame_count; ++f) {
    Pose3D pose;
    for (int j = 0; j < kJointCount; ++j) pose[j] = positions[f * joints + index[j]];
    result.joints_in_world_m.push_back(pose);
  }
  return result;
}

Expected<EvalResult> ReadJointsResult(std::istream& in) {
  using nlohmann::json;
  const json doc = json::parse(in, nullptr, /*allow_exceptions=*/false);
  auto bad = [](const std::string& what) { return MakeError(ErrorKind::kInput, "joints file: " + what); };
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("joints") || !doc.contains("frames") ||
      !doc["joints"].is_array() || !doc["frames"].is_array()) {
    return bad("not a joints file (needs \"joints\" and \"frames\")");
  }
  std::array<int, kJointCount> index{};
  for (int j = 0; j < kJointCount; ++j) {
    const auto& names = doc["joints"];
    const auto it = std::find(names.begin(), names.end(), std::string(kFileNames[j]));
    if (it == names.end()) return bad(fmt::format("no joint '{}'", kFileNames[j]));
    index[j] = static_cast<int>(it - names.begin());
  }
  EvalResult result;
  result.fps = doc.value("fps", 0.0);
  auto point = [](const json& frame, const char* key, int i, int dims, double* out) {
    if (!frame.contains(key) || !frame[key].is_array() || i >= int(frame[key].size())) return false;
    const json& p = frame[key][i];
    if (!p.is_array() || int(p.size()) < dims) return false;
    for (int d = 0; d < dims; ++d) {
      if (!p[d].is_number()) return false;
      out[d] = p[d].get<double>();
    }
    return true;
  };
  const auto& frames = doc["frames"];
  const bool has_image = !frames.empty() && frames[0].contains("image");
  for (size_t f = 0; f < frames.size(); ++f) {
    Pose3D world;
    JointsInImage image;
    for (int j = 0; j < kJointCount; ++j) {
      double w[3], p[2];
      if (!point(frames[f], "world", index[j], 3, w)) return bad(fmt::format("frame {}: bad \"world\"", f));
      world[j] = glm::vec3(w[0], w[1], w[2]);
      if (has_image) {
        if (!point(frames[f], "image", index[j], 2, p)) return bad(fmt::format("frame {}: bad \"image\"", f));
        image[j] = {p[0], p[1]};
      }
    }
    result.joints_in_world_m.push_back(world);
    if (has_image) result.joints_in_image_px.push_back(image);
  }
  return result;
}

}  // namespace vid2rig
