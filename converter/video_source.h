// converter/video_source.h — frames from a video file, an image sequence or a live camera, streamed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "skeleton/status.h"

namespace vid2rig {

struct VideoSourceOptions {
  double fps_override = 0;        // > 0 replaces the container's frame rate
  int max_dimension_px = 8192;    // refuse larger frames (a corrupt header, or not a video)
  int64_t max_frames = 1'000'000; // refuse longer clips: Open() when the container says so, else over_limit()
  // Read the input once, as it comes (a network stream, a pipe): no sampling ahead and no second pass.
  // A camera:N is always live.
  bool live = false;
  bool Check() const { return fps_override >= 0 && max_dimension_px > 0 && max_frames > 0; }
};

// A frame rate a user asks for (--fps of convert, and of synth, which writes video): 0.01 (the lowest rate
// an animation may have) to 1000 frames per second; else a usage error that echoes the value.
Status CheckFpsOption(double fps);

// Kind of input a uri names: "camera:N" is a live camera, a uri with a printf field ("%04d") an image
// sequence, anything else a file FFmpeg decodes.
enum class VideoKind { kFile, kImageSequence, kCamera };
VideoKind VideoKindOf(const std::string& uri);
// A network address (rtsp://, http://, ...): FFmpeg opens it; there is no local file to check.
bool IsUrl(const std::string& uri);

// One open input. Frames are decoded one at a time (never all held in memory). Move-only.
class VideoSource {
 public:
  static Expected<VideoSource> Open(const std::string& uri, const VideoSourceOptions& options);

  VideoSource(VideoSource&&) noexcept;
  VideoSource& operator=(VideoSource&&) noexcept;
  VideoSource(const VideoSource&) = delete;
  VideoSource& operator=(const VideoSource&) = delete;
  ~VideoSource();

  int width() const;
  int height() const;
  double fps() const;
  int64_t frame_count() const;  // the container's estimate; -1 when unknown (camera)
  bool live() const;
  const std::string& uri() const;

  // The next frame (BGR, 8-bit, 3 channels); false at the end. When decoding stops before the container's
  // frame count, truncated() becomes true so the caller can warn instead of silently shortening the clip.
  bool Read(cv::Mat* frame_bgr);
  bool truncated() const;
  // True when Read() stopped at max_frames with frames left (a file whose container under-counted): the
  // caller refuses the clip rather than silently converting its start. A live camera just stops.
  bool over_limit() const;
  int64_t frames_read() const;

  // Up to `count` frames spread evenly across the clip, for a background estimate, read through a second
  // decoder so Read() is not disturbed. Not available for a live camera (kInput error).
  Expected<std::vector<cv::Mat>> Sample(int count);

 private:
  struct State;
  explicit VideoSource(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace vid2rig
