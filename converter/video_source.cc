#include "converter/video_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <regex>

#include <fmt/core.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "exporters/registry.h"

namespace vid2rig {

struct VideoSource::State {
  std::string uri;
  VideoKind kind = VideoKind::kFile;
  VideoSourceOptions options;
  cv::VideoCapture capture;
  int width = 0;
  int height = 0;
  double fps = 0;
  int64_t frame_count = -1;
  int64_t frames_read = 0;
  bool truncated = false;
  bool over_limit = false;
  bool ended = false;
};

namespace {

constexpr double kDefaultFps = 30;

// Converts whatever the decoder gives (gray, BGRA, 16-bit images) to 8-bit BGR.
void ToBgr8(const cv::Mat& decoded, cv::Mat* frame_bgr) {
  cv::Mat eight_bit = decoded;
  if (decoded.depth() != CV_8U) decoded.convertTo(eight_bit, CV_8U, decoded.depth() == CV_16U ? 1.0 / 257 : 1.0);
  if (eight_bit.channels() == 1) {
    cv::cvtColor(eight_bit, *frame_bgr, cv::COLOR_GRAY2BGR);
  } else if (eight_bit.channels() == 4) {
    cv::cvtColor(eight_bit, *frame_bgr, cv::COLOR_BGRA2BGR);
  } else {
    eight_bit.copyTo(*frame_bgr);
  }
}

bool OpenCapture(const std::string& uri, VideoKind kind, cv::VideoCapture* capture) {
  if (kind == VideoKind::kCamera) return capture->open(std::stoi(uri.substr(7)));
  if (kind == VideoKind::kImageSequence) return capture->open(uri, cv::CAP_IMAGES);
  // FFmpeg only: with CAP_ANY, OpenCV tries every backend on a file FFmpeg rejects, and its gphoto2
  // backend then probes USB cameras (slow, and it leaks).
  return capture->open(uri, cv::CAP_FFMPEG);
}

// Whether a file's first 4 KiB are plain text: FFmpeg's tty demuxer "plays" any text file as a video of
// its characters, so a mocap file with the wrong extension (take.bvh.bak) would convert to junk. No video
// container starts with 4 KiB of text (a .y4m's pixels follow its one-line header).
bool LooksLikeText(const std::string& path, std::string* start) {
  std::ifstream in(path, std::ios::binary);
  std::string head(4096, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  *start = head;
  if (head.empty() || head.starts_with("YUV4MPEG2")) return false;  // a raw .y4m: text header, any pixels
  return std::all_of(head.begin(), head.end(), [](char c) {  // printable ASCII and whitespace
    const auto b = static_cast<unsigned char>(c);
    return b == '\t' || b == '\n' || b == '\r' || b == '\f' || (b >= 0x20 && b < 0x7F);
  });
}

// "NAME is a text file, not a video", with the format it looks like when it is one we read.
Error TextInputError(const std::string& path, const std::string& start) {
  std::string hint;
  const size_t first = start.find_first_not_of(" \t\r\n");
  const std::string_view text = first == std::string::npos ? std::string_view() : std::string_view(start).substr(first);
  if (text.starts_with("HIERARCHY")) hint = " (it looks like a BVH file: name it .bvh)";
  else if (text.starts_with("{")) hint = " (JSON: a glTF file is read as .gltf, a joints file as .json)";
  else if (text.starts_with("; FBX")) hint = " (it looks like an ASCII FBX file: name it .fbx)";
  return Error{ErrorKind::kInput, fmt::format("{}: is a text file, not a video{}", path, hint)};
}

}  // namespace

VideoKind VideoKindOf(const std::string& uri) {
  static const std::regex kCamera("^camera:[0-9]+$");
  static const std::regex kPrintfField("%[0-9]*d");
  if (std::regex_match(uri, kCamera)) return VideoKind::kCamera;
  if (std::regex_search(uri, kPrintfField)) return VideoKind::kImageSequence;
  return VideoKind::kFile;
}

bool IsUrl(const std::string& uri) { return uri.find("://") != std::string::npos; }

Status CheckFpsOption(double fps) {
  constexpr double kMinFps = 0.01, kMaxFps = 1000;
  if (fps >= kMinFps && fps <= kMaxFps) return {};
  return MakeError(ErrorKind::kUsage, fmt::format("--fps {} must be within {}-{} frames per second", fps, kMinFps, kMaxFps));
}

VideoSource::VideoSource(std::unique_ptr<State> state) : state_(std::move(state)) {}
VideoSource::VideoSource(VideoSource&&) noexcept = default;
VideoSource& VideoSource::operator=(VideoSource&&) noexcept = default;
VideoSource::~VideoSource() = default;

Expected<VideoSource> VideoSource::Open(const std::string& uri, const VideoSourceOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "video source: invalid options");
  auto state = std::make_unique<State>();
  state->uri = uri;
  state->kind = VideoKindOf(uri);
  state->options = options;
  // A local file is checked first, for a clear message; a URL (rtsp://, http://) goes to FFmpeg as it is.
  const bool url = IsUrl(uri);
  if (state->kind == VideoKind::kFile && !url) {
    // A pipe or a device can be read once: a clip is read twice (the first frame is searched ahead), and
    // the second open of a FIFO would wait for a writer for ever. Checked without opening it, which blocks.
    std::error_code ec;
    const std::filesystem::file_type type = std::filesystem::status(uri, ec).type();
    const bool stream = type == std::filesystem::file_type::fifo || type == std::filesystem::file_type::character ||
                        type == std::filesystem::file_type::socket;
    if (stream && !options.live) {
      return MakeError(ErrorKind::kUsage, fmt::format("{}: is a pipe or a device, which can be read only once: add "
                                                      "--live to convert it as a stream", uri));
    }
    if (!stream) {
      if (auto status = CheckInputFile(uri); !status) return std::unexpected(status.error());
      if (std::string start; LooksLikeText(uri, &start)) return std::unexpected(TextInputError(uri, start));
    }
  }
  if (!OpenCapture(uri, state->kind, &state->capture)) {
    if (url) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: cannot open the stream (no server there, or not a "
                                                      "stream FFmpeg reads)", uri));
    }
    if (state->kind == VideoKind::kCamera) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: cannot open the camera (none with that number, or it is "
                                                      "in use)", uri));
    }
    if (state->kind == VideoKind::kImageSequence) {
      // OpenCV's sequence starts at number 0 or 1 and runs while the files exist.
      return MakeError(ErrorKind::kInput, fmt::format("{}: cannot read this image sequence (no image numbered 0 or 1, "
                                                      "or it does not decode)", uri));
    }
    return MakeError(ErrorKind::kInput, fmt::format("{}: cannot decode this video (not a video FFmpeg "
                                                    "reads, or a file cut off before its index)", uri));
  }
  state->width = static_cast<int>(state->capture.get(cv::CAP_PROP_FRAME_WIDTH));
  state->height = static_cast<int>(state->capture.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (state->width <= 0 || state->height <= 0) {
    // Some readers only know the size after the first frame: peek it through a second capture.
    cv::VideoCapture peek;
    cv::Mat first;
    if (OpenCapture(uri, state->kind, &peek) && peek.read(first) && !first.empty()) {
      state->width = first.cols;
      state->height = first.rows;
    }
  }
  if (state->width <= 0 || state->height <= 0) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: the video has no readable frame", uri));
  }
  if (std::max(state->width, state->height) > options.max_dimension_px) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: frames are {}x{}, larger than the limit of {} px (raise --max-size)", uri,
                                                    state->width, state->height, options.max_dimension_px));
  }
  // An image sequence has no rate of its own (OpenCV reports 1 fps for one).
  const double container_fps = state->kind == VideoKind::kImageSequence ? 0 : state->capture.get(cv::CAP_PROP_FPS);
  state->fps = options.fps_override > 0 ? options.fps_override
               : (std::isfinite(container_fps) && container_fps > 0 && container_fps < 1000) ? container_fps
                                                                                             : kDefaultFps;
  if (state->kind != VideoKind::kCamera) {
    const double count = state->capture.get(cv::CAP_PROP_FRAME_COUNT);
    state->frame_count = std::isfinite(count) && count > 0 ? static_cast<int64_t>(std::llround(count)) : -1;
  }
  // Containers estimate their frame count (duration x rate), so allow one frame of rounding here; Read()
  // catches a clip whose estimate was low.
  if (state->frame_count > options.max_frames + 1) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: the clip has {} frames, more than the limit of {} "
                                                    "(raise --max-frames, or cut the clip)",
                                                    uri, state->frame_count, options.max_frames));
  }
  return VideoSource(std::move(state));
}

int VideoSource::width() const { return state_->width; }
int VideoSource::height() const { return state_->height; }
double VideoSource::fps() const { return state_->fps; }

int64_t VideoSource::frame_count() const { return state_->frame_count; }
bool VideoSource::live() const { return state_->kind == VideoKind::kCamera || state_->options.live; }
const std::string& VideoSource::uri() const { return state_->uri; }
bool VideoSource::truncated() const { return state_->truncated; }
int64_t VideoSource::frames_read() const { return state_->frames_read; }

bool VideoSource::over_limit() const { return state_->over_limit; }

bool VideoSource::Read(cv::Mat* frame_bgr) {
  State& s = *state_;
  if (s.ended) return false;
  cv::Mat decoded;
  if (s.frames_read >= s.options.max_frames) {
    // One frame past the limit decides whether the clip is longer than allowed (not just exactly as long).
    s.ended = true;
    s.over_limit = !live() && s.capture.grab();
    return false;
  }
  if (!s.capture.read(decoded) || decoded.empty() || decoded.cols != s.width || decoded.rows != s.height) {
    s.ended = true;
    // Containers round their frame-count estimate: only a clear shortfall counts as truncation.
    if (s.frame_count > 0 && s.frames_read + 1 < s.frame_count && !live()) s.truncated = true;
    return false;
  }
  ToBgr8(decoded, frame_bgr);
  ++s.frames_read;
  return true;
}

Expected<std::vector<cv::Mat>> VideoSource::Sample(int count) {
  const State& s = *state_;
  if (live()) return MakeError(ErrorKind::kInput, fmt::format("{}: a live camera cannot be sampled ahead", s.uri));
  if (count <= 0) return std::vector<cv::Mat>{};
  cv::VideoCapture sampler;
  if (!OpenCapture(s.uri, s.kind, &sampler)) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: cannot reopen the video to sample it", s.uri));
  }
  // Decode sequentially and keep evenly spaced frames: seeking in long-GOP streams (H.264, VP9) is not
  // frame-exact in every FFmpeg build, and a sequential pass holds only the kept frames.
  const int64_t known = std::min<int64_t>(s.frame_count > 0 ? s.frame_count : count, s.options.max_frames);
  const int64_t total = std::max<int64_t>(known, count);
  std::vector<int64_t> wanted;
  for (int i = 0; i < count; ++i) {
    const int64_t index = count == 1 ? 0 : static_cast<int64_t>(std::llround(double(i) * (total - 1) / (count - 1)));
    if (wanted.empty() || wanted.back() != index) wanted.push_back(index);
  }
  std::vector<cv::Mat> samples;
  cv::Mat decoded;
  size_t next = 0;
  for (int64_t index = 0; next < wanted.size() && index < s.options.max_frames; ++index) {
    if (!sampler.grab()) break;
    if (index != wanted[next]) continue;
    if (!sampler.retrieve(decoded) || decoded.empty()) break;
    cv::Mat frame;
    ToBgr8(decoded, &frame);
    samples.push_back(std::move(frame));
    ++next;
  }
  if (samples.empty()) return MakeError(ErrorKind::kInput, fmt::format("{}: no frame could be decoded", s.uri));
  return samples;
}

}  // namespace vid2rig
