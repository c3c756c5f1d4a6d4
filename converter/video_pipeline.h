// converter/video_pipeline.h — video in, body-model take out: the paper's four stages end to end.
//
//   segmentation -> first usable frame -> first-frame joints (+ facing) -> LK tracking forward and
//   backward -> 2D smoothing -> scale and bone lengths -> depth with decided signs -> positions to
//   rotations. The pipeline owns the loop over frames and the I/O (video, plate); stages hold none.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "converter/facing.h"
#include "converter/first_frame_joints.h"
#include "converter/lift.h"
#include "converter/segmentation.h"
#include "converter/smoothing.h"
#include "converter/tracker.h"
#include "converter/video_source.h"
#include "skeleton/animation.h"

namespace vid2rig {

struct VideoConvertOptions {
  std::string input;                // video file, image sequence "dir/%04d.png" or "camera:N"
  double subject_height_m = 1.75;   // metric scale
  std::string facing = "auto";      // front | back | auto
  std::string background_path;      // clean plate; empty = estimate from the clip
  int first_frame_search = 300;     // frames scanned for a usable (upright, symmetric, whole) first frame
  int min_frames = 2;               // a shorter clip is refused
  VideoSourceOptions video;
  SegmentationOptions segmentation;
  FirstFrameOptions first_frame;
  FacingOptions facing_options;
  TrackerOptions tracker;
  SmoothingOptions smoothing;
  LiftOptions lift;
  // Called as the work goes on, for a user watching a long clip: the stage ("background", "finding the
  // first frame", "tracking", "tracking back", "depth"), and frames done of `total` (-1: unknown, a live
  // input; 0: a stage not counted in frames, called once as it starts).
  // On the pipeline's thread; empty: not called.
  std::function<void(std::string_view stage, int64_t done, int64_t total)> progress;

  Status Check() const;
};

// What the pipeline decided, for the user (stderr) and the tests.
struct VideoConvertReport {
  int frames = 0;
  int first_frame = -1;              // the frame the joints were placed on
  std::string first_frame_reason;    // why earlier frames were not usable, if any
  std::string segmentation_method;
  std::string background_note;
  Facing facing = Facing::kFront;
  bool facing_decided = false;       // false: auto found weak evidence and assumed front
  std::string facing_cue;
  int max_people = 0;
  bool truncated = false;            // decoding stopped early: what was readable was converted
  std::vector<std::string> warnings;  // e.g. "frames 40-52: person lost, joints held with low confidence"
  std::vector<Pose2D> poses_2d;      // per frame, image pixels (after smoothing)
  std::vector<Pose3D> poses_3d;      // per frame, world frame
};

Expected<Take> ConvertVideo(const VideoConvertOptions& options, VideoConvertReport* report);

}  // namespace vid2rig
