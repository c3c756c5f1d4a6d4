#include "converter/video_pipeline.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "exporters/registry.h"
#include "skeleton/anthropometry.h"
#include "skeleton/body_model.h"
#include "skeleton/positions_to_rotations.h"

namespace vid2rig {
namespace {

using namespace body;

Status CheckStage(bool ok, const char* stage) {
  return ok ? Status{} : MakeError(ErrorKind::kUsage, fmt::format("bad {} options", stage));
}

Facing ParseFacing(const std::string& facing) { return facing == "back" ? Facing::kBack : Facing::kFront; }

// The background model the options ask for: the plate, MOG2 for a camera, else the clip's median.
Expected<BackgroundModel> MakeBackground(const VideoConvertOptions& options, VideoSource* source) {
  if (source->live() && options.background_path.empty()) return AdaptiveBackground();
  // The plate is read first: a wrong path is said before the clip is sampled (a pass through it).
  cv::Mat plate;
  if (!options.background_path.empty()) {
    if (auto status = CheckInputFile(options.background_path); !status) return std::unexpected(status.error());
    plate = cv::imread(options.background_path, cv::IMREAD_COLOR);
    if (plate.empty()) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: cannot read the background plate (PNG or JPEG)",
                                                      options.background_path));
    }
  }
  Expected<std::vector<cv::Mat>> samples =
      source->live() ? std::vector<cv::Mat>{} : source->Sample(options.segmentation.max_background_samples);
  if (!samples) return std::unexpected(samples.error());
  if (!plate.empty()) return BackgroundFromPlate(plate, *samples, options.segmentation);
  return BackgroundFromSamples(*samples, options.segmentation);
}

// Upper bound of each bone's image length. The first frame is upright and fronto-parallel, so its image
// bones are about s * L: the bound is the longer of that and the anthropometric length x s, with room for
// the first frame's placement error and for a limb turning a little toward the image plane.
constexpr double kBoneLimitMargin = 1.1;
std::array<float, kJointCount> ImageBoneLimits(const Pose2D& first_pose, double pixels_per_metre,
                                               double subject_height_m) {
  const Skeleton standard = StandardSkeleton(subject_height_m);
  std::array<float, kJointCount> limits{};
  for (int j = 1; j < kJointCount; ++j) {
    const cv::Point2f bone = first_pose.joint_in_image_px[j] - first_pose.joint_in_image_px[kParents[j]];
    const double nominal_px = glm::length(standard.rest_offsets_m[j]) * pixels_per_metre;
    limits[j] = static_cast<float>(kBoneLimitMargin * std::max<double>(std::hypot(bone.x, bone.y), nominal_px));
  }
  return limits;
}

cv::Mat Gray(const cv::Mat& bgr) {
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

// Frames before the first usable one, kept (PNG-compressed, so a late start does not hold raw video in
// memory) for tracking backward in time. In colour: the tracker's hand-colour cue needs it.
struct BufferedFrame {
  std::vector<uchar> bgr_png, mask_png;
};

BufferedFrame Compress(const cv::Mat& frame_bgr, const cv::Mat& mask) {
  BufferedFrame b;
  cv::imencode(".png", frame_bgr, b.bgr_png, {cv::IMWRITE_PNG_COMPRESSION, 1});
  if (!mask.empty()) cv::imencode(".png", mask, b.mask_png, {cv::IMWRITE_PNG_COMPRESSION, 1});
  return b;
}

// "frames 40-52" ranges of the frames where the person was not found.
void ReportLostRanges(const std::vector<bool>& lost, VideoConvertReport* report) {
  for (size_t f = 0; f < lost.size();) {
    if (!lost[f]) {
      ++f;
      continue;
    }
    size_t end = f;
    while (end + 1 < lost.size() && lost[end + 1]) ++end;
    report->warnings.push_back(fmt::format("frames {}-{}: person lost, joints held with low confidence", f, end));
    f = end + 1;
  }
}

// The search for the first usable frame: the first frame that passes, else the best-scoring one, and why
// the frames before it did not pass.
struct FirstFrameSearch {
  int best = -1;
  double best_score = -1;
  std::string first_reason;
  // True when frame `index` is usable.
  bool Consider(int index, const Silhouette& silhouette, const FirstFrameOptions& options) {
    if (!silhouette.found) {
      if (first_reason.empty()) first_reason = fmt::format("frame {}: no person", index);
      return false;
    }
    const FrameUsability usability = AssessFirstFrame(silhouette.mask, options);
    if (usability.usable) return true;
    if (first_reason.empty()) first_reason = fmt::format("frame {}: {}", index, usability.reason);
    if (usability.score > best_score) best_score = usability.score, best = index;
    return false;
  }
  Error NoPerson(int frames, const BackgroundModel& model) const {
    return Error{ErrorKind::kNoPerson, fmt::format("no person in view in the first {} frames (segmentation: {}); "
                                                   "check the clip, or give a clean plate with --background",
                                                   frames, model.method)};
  }
  void WarnNoneUsable(int used, VideoConvertReport* report) const {
    report->first_frame_reason = first_reason;
    report->warnings.push_back(fmt::format("no upright, symmetric, whole-body frame found ({}); using frame {}",
                                           first_reason, used));
  }
};

// Scans a clip (not a live stream: it is opened again) for the first usable frame: returns its index, or the
// best-scoring frame when none is usable. kNoPerson when no frame holds a person.
Expected<int> FindFirstFrame(const VideoConvertOptions& options, const BackgroundModel& model,
                             VideoConvertReport* report) {
  Expected<VideoSource> source = VideoSource::Open(options.input, options.video);
  if (!source) return std::unexpected(source.error());
  Segmenter segmenter(model, options.segmentation);
  FirstFrameSearch search;
  cv::Mat frame;
  int index = 0;
  for (; index < options.first_frame_search && source->Read(&frame); ++index) {
    if (search.Consider(index, segmenter.Segment(frame), options.first_frame)) return index;
  }
  if (search.best < 0) return std::unexpected(search.NoPerson(index, model));
  search.WarnNoneUsable(search.best, report);
  return search.best;
}

}  // namespace

Status VideoConvertOptions::Check() const {
  if (input.empty()) return MakeError(ErrorKind::kUsage, "no video input");
  if (!(subject_height_m >= 0.5 && subject_height_m <= 2.6)) return MakeError(ErrorKind::kUsage, "bad subject height");
  if (facing != "auto" && facing != "front" && facing != "back") return MakeError(ErrorKind::kUsage, "bad --facing");
  if (first_frame_search < 1 || min_frames < 1) return MakeError(ErrorKind::kUsage, "bad frame limits");
  for (const Status& s : {CheckStage(video.Check(), "video"), CheckStage(segmentation.Check(), "segmentation"),
                          CheckStage(first_frame.Check(), "first-frame"), CheckStage(facing_options.Check(), "facing"),
                          CheckStage(tracker.Check(), "tracker"), CheckStage(smoothing.Check(), "smoothing"),
                          CheckStage(lift.Check(), "depth")}) {
    if (!s) return s;
  }
  return {};
}

Expected<Take> ConvertVideo(const VideoConvertOptions& options, VideoConvertReport* report) {
  if (auto status = options.Check(); !status) return std::unexpected(status.error());
  *report = VideoConvertReport{};
  Expected<VideoSource> source = VideoSource::Open(options.input, options.video);
  if (!source) return std::unexpected(source.error());
  if (!source->live() && source->frame_count() >= 0 && source->frame_count() < options.min_frames) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: {} frame(s): a clip needs at least {} frames to track",
                                                    options.input, source->frame_count(), options.min_frames));
  }
  if (options.progress) options.progress("background", 0, 0);
  Expected<BackgroundModel> model = MakeBackground(options, &*source);
  if (!model) return std::unexpected(model.error());
  report->segmentation_method = model->method;
  report->background_note = model->note;
  if (!model->warning.empty()) report->warnings.push_back(model->warning);

  // A clip is scanned ahead for its first usable frame. A live stream can be read only once: its first
  // usable frame is taken as it comes; when none comes within the search, the next frame with the person
  // in view (the best-scoring one has gone by).
  int first_frame = -1;
  // A live stream's search runs in the loop below, until its first tracked frame: the same stage.
  if (options.progress) options.progress("finding the first frame", 0, 0);
  if (!source->live()) {
    Expected<int> found = FindFirstFrame(options, *model, report);
    if (!found) return std::unexpected(found.error());
    first_frame = *found;
  }
  FirstFrameSearch live_search;

  // One streaming pass: buffer the frames before the first one, place the joints, track forward.
  Segmenter segmenter(*model, options.segmentation);
  std::vector<BufferedFrame> before;
  std::vector<Pose2D> poses;
  std::vector<bool> lost;
  std::optional<JointTracker> tracker;
  cv::Mat frame, first_gray, first_bgr, first_mask;
  Pose2D first_pose;
  double pixels_per_metre = 0;
  for (int index = 0; source->Read(&frame); ++index) {
    const Silhouette silhouette = segmenter.Segment(frame);
    report->max_people = std::max(report->max_people, silhouette.people);
    lost.push_back(!silhouette.found);
    const cv::Mat gray = Gray(frame);
    const cv::Mat mask = silhouette.found ? silhouette.mask : cv::Mat();
    if (first_frame < 0) {
      if (live_search.Consider(index, silhouette, options.first_frame)) {
        first_frame = index;
      } else if (index + 1 >= options.first_frame_search) {
        if (live_search.best < 0) return std::unexpected(live_search.NoPerson(index + 1, *model));
        // Out of usable frames: the next one with the person in view.
        if (silhouette.found) live_search.WarnNoneUsable(index, report), first_frame = index;
      }
    }
    if (first_frame < 0 || index < first_frame) {
      before.push_back(Compress(frame, mask));
      poses.emplace_back();
      continue;
    }
    if (index == first_frame) {
      report->first_frame = first_frame;
      if (!silhouette.found) return MakeError(ErrorKind::kNoPerson, fmt::format("frame {}: person lost", index));
      Facing facing = ParseFacing(options.facing);
      Expected<Pose2D> pose = LocateFirstFrameJoints(silhouette.mask, facing, options.first_frame);
      if (!pose) return std::unexpected(WithContext(pose.error(), fmt::format("frame {}: ", index)));
      report->facing_decided = options.facing != "auto";
      if (options.facing == "auto") {
        const FacingEvidence evidence = DetectFacing(frame, *pose, options.facing_options);
        report->facing_decided = evidence.decided;
        report->facing_cue = evidence.cue;
        facing = evidence.decided ? evidence.facing : Facing::kFront;
        if (facing != Facing::kFront) pose = LocateFirstFrameJoints(silhouette.mask, facing, options.first_frame);
        if (!pose) return std::unexpected(pose.error());
      }
      report->facing = facing;
      // Scale from the silhouette's height: the figure spans the subject's height.
      pixels_per_metre = silhouette.box.height / options.subject_height_m;
      tracker.emplace(options.tracker, ImageBoneLimits(*pose, pixels_per_metre, options.subject_height_m),
                      silhouette.box.height);
      tracker->Start(gray, *pose, silhouette.mask, frame);
      first_pose = *pose;
      first_gray = gray;
      first_bgr = frame.clone();
      first_mask = silhouette.mask;
      poses.push_back(*pose);
      continue;
    }
    poses.push_back(tracker->Track(gray, mask, frame));
    if (options.progress) options.progress("tracking", index + 1, source->live() ? -1 : source->frame_count());
  }
  if (first_frame < 0) {  // a live stream that ended before its first frame was found
    if (poses.empty()) {  // not one frame: not a stream FFmpeg can read as it comes
      return MakeError(ErrorKind::kInput, fmt::format("{}: no frame of the stream could be decoded (an MP4 read "
                                                      "from a pipe needs its index at the start: remux it with "
                                                      "'ffmpeg -i IN.mp4 -c copy -movflags +faststart OUT.mp4')",
                                                      options.input));
    }
    if (live_search.best < 0) return std::unexpected(live_search.NoPerson(static_cast<int>(poses.size()), *model));
    return MakeError(ErrorKind::kNoPerson, fmt::format("{}: the stream ended before an upright, symmetric, "
                                                       "whole-body frame ({})", options.input, live_search.first_reason));
  }
  if (source->over_limit()) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: the clip is longer than the limit of {} frames (raise "
                                                    "--max-frames, or cut the clip)",
                                                    options.input, options.video.max_frames));
  }
  report->truncated = source->truncated();
  if (source->truncated()) {
    report->warnings.push_back(fmt::format("the video ends early after {} readable frames (truncated?); "
                                           "converted what was readable", poses.size()));
  }
  if (static_cast<int>(poses.size()) < options.min_frames) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: only {} readable frame(s): a clip needs at least {}",
                                                    options.input, poses.size(), options.min_frames));
  }
  // Backward in time from the first frame, so every video frame has joints.
  if (!before.empty()) {
    TrackerOptions backward_options = options.tracker;
    backward_options.backward_in_time = true;
    JointTracker backward(backward_options, ImageBoneLimits(first_pose, pixels_per_metre, options.subject_height_m),
                          pixels_per_metre * options.subject_height_m);
    backward.Start(first_gray, first_pose, first_mask, first_bgr);
    for (int index = static_cast<int>(before.size()) - 1; index >= 0; --index) {
      const cv::Mat bgr = cv::imdecode(before[index].bgr_png, cv::IMREAD_COLOR);
      const cv::Mat mask = before[index].mask_png.empty() ? cv::Mat() : cv::imdecode(before[index].mask_png, cv::IMREAD_GRAYSCALE);
      poses[index] = backward.Track(Gray(bgr), mask, bgr);
      before[index] = {};
      if (options.progress) options.progress("tracking back", static_cast<int64_t>(before.size()) - index, before.size());
    }
  }
  ReportLostRanges(lost, report);
  report->frames = static_cast<int>(poses.size());

  const double fps = options.video.fps_override > 0 ? options.video.fps_override : source->fps();
  if (options.smoothing.method == SmoothingMethod::kButterworth &&
      options.smoothing.cutoff_hz >= ButterworthMaxCutoffHz(fps)) {
    report->warnings.push_back(fmt::format("the joint tracks are not smoothed: a cutoff of {} Hz is too high for {:.4g} fps "
                                           "(the filter needs one under {:.3g} Hz)",
                                           options.smoothing.cutoff_hz, fps, ButterworthMaxCutoffHz(fps)));
  }
  SmoothPoses2D(&poses, fps, options.smoothing);
  if (options.progress) options.progress("depth", 0, 0);
  const BodyScale scale = EstimateBodyScale(poses, options.subject_height_m, first_frame);
  Expected<std::vector<Pose3D>> lifted = LiftSequence(poses, fps, scale, report->facing, options.lift);
  if (!lifted) return std::unexpected(lifted.error());

  Take take;
  take.subject_height_m = options.subject_height_m;
  std::vector<glm::vec3> joints_in_world_m;
  joints_in_world_m.reserve(lifted->size() * kJointCount);
  for (const Pose3D& pose : *lifted) joints_in_world_m.insert(joints_in_world_m.end(), pose.begin(), pose.end());
  take.skeleton = FitSkeleton(joints_in_world_m, options.subject_height_m);
  PositionsToRotationsJob solve;
  solve.skeleton = &take.skeleton;
  solve.joints_in_world_m = joints_in_world_m;
  solve.fps = fps;
  solve.output = &take.animation;
  if (auto status = solve.Run(); !status) return std::unexpected(status.error());

  ImageTrack image;
  image.width_px = source->width();
  image.height_px = source->height();
  for (const Pose2D& pose : poses) {
    for (int j = 0; j < kJointCount; ++j) {
      image.joints_in_image_px.emplace_back(pose.joint_in_image_px[j].x, pose.joint_in_image_px[j].y);
      image.confidence.push_back(std::clamp(pose.confidence[j], 0.0f, 1.0f));
    }
  }
  take.image = std::move(image);
  report->poses_2d = std::move(poses);
  report->poses_3d = std::move(*lifted);
  return take;
}

}  // namespace vid2rig
