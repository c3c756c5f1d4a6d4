// converter/synth.h — renders any mocap as a monocular video with known truth (`vid2rig synth`).
//
// A textured figure (capsules for limbs, a torso panel, an ellipse head) is drawn back to front over a
// static room, so segmentation has a clean silhouette and optical flow has texture that moves with each
// body part. The stage does no file I/O: frames go to a sink, the command writes video and truth.
#pragma once

#include <array>
#include <functional>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <opencv2/core.hpp>

#include "converter/pose.h"
#include "skeleton/animation.h"
#include "skeleton/status.h"

namespace vid2rig {

enum class SynthCameraKind { kOrtho, kPerspective };

struct SynthOptions {
  int width_px = 640;
  int height_px = 480;
  SynthCameraKind camera = SynthCameraKind::kOrtho;
  double distance_m = 4.0;         // perspective: camera to the subject's start position
  double yaw_deg = 0;              // camera turned around the subject (about world Y), from the front
  double noise_sigma = 2.0;        // sensor noise, 8-bit levels (std of a Gaussian per pixel and channel)
  double arm_angle_deg = 20;       // start pose: arms this far from the body (10 hanging, 90 T-pose)
  int hold_frames = 8;             // frames of the symmetric frontal start pose
  int blend_frames = 10;           // frames blending the start pose into the mocap's first frame
  // Mocap frames dropped before anything else; -1 (auto) drops a leading reference pose
  // (LeadingReferenceFrames), which would otherwise be blended into and then left in one frame.
  int skip_frames = -1;
  double fps = 30;                 // output frame rate; the mocap is resampled to it
  int max_frames = 0;              // 0 = every frame
  unsigned seed = 1;               // textures, background and noise
  double subject_height_m = 1.75;  // the figure is scaled to this standing height
  double figure_fill = 0.78;       // standing height / image height (perspective: at the start distance)

  Status Check() const;
};

// The camera: world (metres, Y up, subject faces +Z at the start) to image pixels. The camera sits on a
// circle around the start position (x = z = 0) at half the subject's height, looking horizontally.
struct SynthCamera {
  SynthCameraKind kind = SynthCameraKind::kOrtho;
  double yaw_rad = 0;
  double distance_m = 4;
  double pixels_per_metre = 200;  // ortho: everywhere; perspective: at the start distance
  double pivot_height_m = 0.875;  // the world height imaged on the image centre row
  cv::Point2d centre_px;

  // Camera frame: x image right, y up, z toward the camera, origin at the pivot.
  glm::dvec3 CameraFromWorld(const glm::dvec3& point_in_world_m) const;
  cv::Point2d Project(const glm::dvec3& point_in_world_m) const;
  // Image pixels per metre at this world point (perspective scales with depth).
  double PixelsPerMetreAt(const glm::dvec3& point_in_world_m) const;
};

SynthCamera MakeSynthCamera(const SynthOptions& options);

// How many leading frames of a mocap take (any rig, Y up) are a reference pose rather than motion: 1 when a
// joint moves more than 6 % of the rest pose's height from frame 0 to frame 1 and more than 4x its largest
// step over the next 10 frames, else 0. CMU's BVH conversions (cgspeed) start with such a T-pose frame;
// rendered, the figure would snap from it to the motion in one frame (70-100 px at the hands), which no
// video shows. Two reference frames in a row, or a clip whose motion is as fast as the snap, are not
// detected: `SynthOptions::skip_frames` (`--skip`) says how many to drop.
int LeadingReferenceFrames(const Take& mocap);

// The body-model take to render: mocap of any known rig (retarget.h) scaled to the subject's height,
// turned to face +Z with the abdomen at x = z = 0 and the floor at y = 0, resampled to options.fps,
// after `hold_frames` of a symmetric standing pose and `blend_frames` blending into the mocap (without its
// first `skip_frames`).
// Bone lengths are the mocap's (left and right averaged) and constant over the clip.
Expected<Take> MakeSynthTake(const Take& mocap, const SynthOptions& options);

// A procedural room (wall, floor with perspective lines, coloured rectangles and discs), noise-free.
cv::Mat MakeRoomBackground(const SynthOptions& options);

// One rendered frame.
struct SynthFrame {
  int index = 0;
  cv::Mat image_bgr;  // CV_8UC3, with sensor noise
  cv::Mat part_ids;   // CV_8U: 0 background, else 1 + the index of the body part drawn there
  std::array<cv::Point2d, body::kJointCount> joints_in_image_px{};
  Pose3D joints_in_world_m{};
};

// Draws frames of a figure over a fixed background (noise-free, CV_8UC3 of the options' size).
class SynthRenderer {
 public:
  SynthRenderer(const SynthOptions& options, cv::Mat background_bgr);

  const SynthCamera& camera() const { return camera_; }
  // Renders the pose into *frame (its buffers are reused between calls).
  void Render(const Pose3D& joints_in_world_m, int frame_index, SynthFrame* frame) const;
  // The empty scene with the same kind of noise as the frames (a background plate).
  cv::Mat BackgroundPlate() const;

 private:
  SynthOptions options_;
  SynthCamera camera_;
  cv::Mat background_bgr_;
  std::vector<cv::Mat> textures_;  // CV_8UC3 per part material, fixed for the clip
};

// Per-frame sink; an error stops the rendering and is returned.
using SynthFrameSink = std::function<Status(const SynthFrame&)>;

// Renders every frame of a body-model take (MakeSynthTake's output) to the sink, in order.
Status RenderSynthTake(const Take& take, const SynthRenderer& renderer, const SynthFrameSink& sink);

// Ground truth of a synthetic clip (the shared data/synthetic/*.truth.json format).
struct SynthTruth {
  double fps = 30;
  int width_px = 0;
  int height_px = 0;
  std::string camera = "ortho";  // "ortho" or "persp"
  double pixels_per_metre = 0;
  double subject_height_m = 1.75;
  int start_frames = 0;    // frames of the symmetric standing start pose
  int lead_in_frames = 0;  // frames before the subject is in view (0: always in view)
  std::vector<std::array<cv::Point2d, body::kJointCount>> joints_in_image_px;  // [frame][joint]
  std::vector<Pose3D> joints_in_world_m;                                       // [frame][joint]
};

// The truth header for a clip rendered with these options (frames are appended by the caller).
SynthTruth MakeSynthTruthHeader(const SynthOptions& options, const SynthCamera& camera);

Status WriteSynthTruth(const SynthTruth& truth, std::ostream& out);
Expected<SynthTruth> ReadSynthTruth(std::istream& in);

}  // namespace vid2rig
