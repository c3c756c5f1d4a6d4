// converter/eval.h — scores a conversion against synthetic ground truth (`vid2rig eval`).
//
// Same definitions as the shared tools/score.py, so the numbers agree with it: 3D from the result's own
// forward kinematics (what an animator gets), hip-centred MPJPE and Procrustes-aligned PA-MPJPE over the
// 14 tracked joints; 2D from the joints file's "image" as the paper's error rate |J - J'| / max(W, H),
// worst of every 50th frame (its Table 1 protocol) and over all frames; PCK@2 %. Plus the bone-length
// constancy of the result (std over frames of every bone), which score.py leaves out.
#pragma once

#include <array>
#include <istream>
#include <span>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <opencv2/core/types.hpp>

#include "converter/pose.h"
#include "converter/synth.h"
#include "skeleton/status.h"

namespace vid2rig {

using JointsInImage = std::array<cv::Point2d, body::kJointCount>;

// A result to score: body-model joints per frame, in the world (metres, as written) and in the image.
struct EvalResult {
  std::vector<Pose3D> joints_in_world_m;          // empty: no 3D scores
  std::vector<JointsInImage> joints_in_image_px;  // empty: no 2D scores
  double fps = 0;                                 // of the 3D source (BVH frame rate); 0 = unknown
};

struct EvalReport {
  int frames_truth = 0;
  int frames_result = 0;  // score.py's frames_bvh
  double result_fps = 0;
  bool has_3d = false;
  bool has_2d = false;
  // 3D, over min(truth, result) frames.
  double mpjpe_mm = 0;
  double pa_mpjpe_mm = 0;
  std::array<double, 14> mpjpe_mm_per_joint{};  // body::kTrackedJoints order
  double root_abs_z_max_m = 0;
  std::array<double, body::kJointCount> bone_length_std_mm{};  // bone ending at each joint; [0] unused
  double bone_length_std_mm_max = 0;
  // 2D, fractions of max(width, height) expressed in percent.
  double err2d_mean_pct = 0;
  double err2d_p95_pct = 0;
  double err2d_max_pct = 0;            // over every frame
  double err2d_max_pct_every50 = 0;    // frames 0, 50, 100, ...: the paper's protocol
  double err2d_first_frame_max_pct = 0;
  double pck2 = 0;  // share (0-1) of joint positions within 2 % of max(width, height)
  std::array<double, 14> err2d_max_pct_per_joint_every50{};
  std::array<double, 14> err2d_max_pct_per_joint{};
};

Expected<EvalReport> Evaluate(const SynthTruth& truth, const EvalResult& result);

// The same result with every joint's depth (world z) set to 0: the baseline that depth recovery must beat
// (tests/bench/accuracy.py's "flat").
EvalResult WithFlatDepth(EvalResult result);

// The similarity transform (scale, rotation, translation) taking `x` closest to `y` in least squares,
// applied to `x` (score.py's procrustes: no reflection).
std::vector<glm::dvec3> ProcrustesAligned(std::span<const glm::dvec3> x, std::span<const glm::dvec3> y);

// score.py's one-line JSON (same keys, same rounding) plus bone_length_std_mm and the all-frames maxima.
std::string EvalReportJson(const EvalReport& report);
// A readable table: summary lines and one row per tracked joint.
std::string EvalReportTable(const EvalReport& report);

// Result readers (the command opens the files). A BVH's body-model joints (by node name, file units,
// no unit or axis fixing, as score.py reads it); `frames`/`fps` receive its frame count and rate.
Expected<EvalResult> ReadBvhResult(std::istream& in);
// A joints file's "world" and, when present, "image" joints, looked up by name.
Expected<EvalResult> ReadJointsResult(std::istream& in);

}  // namespace vid2rig
