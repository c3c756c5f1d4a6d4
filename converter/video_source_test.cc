#include "converter/video_source.h"

#include <filesystem>

#include <sys/stat.h>

#include <fmt/core.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace vid2rig {
namespace {

namespace fs = std::filesystem;

// Frame i is a flat grey of level 10 * i, so a decoded frame tells its index even after compression.
cv::Mat Numbered(int i) { return cv::Mat(96, 128, CV_8UC3, cv::Scalar::all(10 * i + 5)); }
int IndexOf(const cv::Mat& frame) { return static_cast<int>(std::lround((cv::mean(frame)[0] - 5) / 10)); }

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("vid2rig_video_source_{}_{}", name, ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

fs::path WriteVideo(const fs::path& dir, int frames) {
  const fs::path path = dir / "clip.avi";
  cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25, cv::Size(128, 96));
  if (!writer.isOpened()) return {};
  for (int i = 0; i < frames; ++i) writer.write(Numbered(i));
  return path;
}

TEST(VideoKindOf, CamerasSequencesAndFiles) {
  EXPECT_EQ(VideoKindOf("camera:0"), VideoKind::kCamera);
  EXPECT_EQ(VideoKindOf("frames/%04d.png"), VideoKind::kImageSequence);
  EXPECT_EQ(VideoKindOf("clip.mp4"), VideoKind::kFile);
  EXPECT_EQ(VideoKindOf("camera:x"), VideoKind::kFile);
}

TEST(VideoSource, StreamsAFileAndSamplesWithoutDisturbingRead) {
  const fs::path dir = TempDir("file");
  const fs::path path = WriteVideo(dir, 20);
  if (path.empty()) GTEST_SKIP() << "this OpenCV cannot write MJPG";
  auto video = VideoSource::Open(path.string(), {});
  ASSERT_TRUE(video.has_value()) << video.error().message;
  EXPECT_EQ(video->width(), 128);
  EXPECT_EQ(video->height(), 96);
  EXPECT_NEAR(video->fps(), 25, 1e-6);
  EXPECT_EQ(video->frame_count(), 20);
  EXPECT_FALSE(video->live());

  cv::Mat frame;
  ASSERT_TRUE(video->Read(&frame));
  ASSERT_TRUE(video->Read(&frame));
  EXPECT_EQ(IndexOf(frame), 1);
  const auto samples = video->Sample(5);
  ASSERT_TRUE(samples.has_value()) << samples.error().message;
  ASSERT_EQ(samples->size(), 5u);
  std::vector<int> indices;
  for (const cv::Mat& s : *samples) indices.push_back(IndexOf(s));
  EXPECT_EQ(indices, (std::vector<int>{0, 5, 10, 14, 19}));
  // Reading carries on where it was.
  int read = 2;
  ASSERT_TRUE(video->Read(&frame));
  EXPECT_EQ(IndexOf(frame), 2);
  ++read;
  while (video->Read(&frame)) ++read;
  EXPECT_EQ(read, 20);
  EXPECT_FALSE(video->truncated());
  EXPECT_EQ(frame.type(), CV_8UC3);
  fs::remove_all(dir);
}

TEST(VideoSource, FpsOverrideAndFrameLimit) {
  const fs::path dir = TempDir("options");
  const fs::path path = WriteVideo(dir, 10);
  if (path.empty()) GTEST_SKIP() << "this OpenCV cannot write MJPG";
  VideoSourceOptions options;
  options.fps_override = 60;
  options.max_frames = 4;
  // The container says 10 frames: a limit of 4 refuses the clip up front, naming the option to raise.
  auto refused = VideoSource::Open(path.string(), options);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().kind, ErrorKind::kInput);
  EXPECT_NE(refused.error().message.find("--max-frames"), std::string::npos) << refused.error().message;
  // A limit exactly at the clip's length reads every frame and is not over the limit.
  options.max_frames = 10;
  auto video = VideoSource::Open(path.string(), options);
  ASSERT_TRUE(video.has_value()) << video.error().message;
  EXPECT_EQ(video->fps(), 60);
  cv::Mat frame;
  int read = 0;
  while (video->Read(&frame)) ++read;
  EXPECT_EQ(read, 10);
  EXPECT_FALSE(video->over_limit());
  // Within the container's rounding allowance (one frame), Read() stops at the limit and reports it.
  options.max_frames = 9;
  auto under = VideoSource::Open(path.string(), options);
  ASSERT_TRUE(under.has_value()) << under.error().message;
  read = 0;
  while (under->Read(&frame)) ++read;
  EXPECT_EQ(read, 9);
  EXPECT_TRUE(under->over_limit());
  options.max_frames = 100;
  options.max_dimension_px = 100;
  auto too_big = VideoSource::Open(path.string(), options);
  ASSERT_FALSE(too_big.has_value());
  EXPECT_EQ(too_big.error().kind, ErrorKind::kInput);
  EXPECT_NE(too_big.error().message.find("--max-size"), std::string::npos) << too_big.error().message;
  fs::remove_all(dir);
}

TEST(VideoSource, ReadsAnImageSequence) {
  const fs::path dir = TempDir("sequence");
  for (int i = 0; i < 6; ++i) cv::imwrite((dir / fmt::format("{:04d}.png", i)).string(), Numbered(i));
  auto video = VideoSource::Open((dir / "%04d.png").string(), {});
  ASSERT_TRUE(video.has_value()) << video.error().message;
  EXPECT_EQ(video->width(), 128);
  cv::Mat frame;
  std::vector<int> indices;
  while (video->Read(&frame)) indices.push_back(IndexOf(frame));
  EXPECT_EQ(indices, (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(video->fps(), 30);  // a sequence has no rate of its own (OpenCV reports 1 fps)
  fs::remove_all(dir);
}

// A named pipe without --live: refused at once, without opening it (which would wait for a writer), since a
// clip is read twice and a pipe only once.
TEST(VideoSource, APipeNeedsLive) {
  const fs::path dir = TempDir("fifo");
  const fs::path fifo = dir / "clip.mp4";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto opened = VideoSource::Open(fifo.string(), {});
  ASSERT_FALSE(opened);
  EXPECT_EQ(opened.error().kind, ErrorKind::kUsage);
  EXPECT_EQ(opened.error().message, fifo.string() + ": is a pipe or a device, which can be read only once: add --live "
                                                     "to convert it as a stream");
  fs::remove_all(dir);
}

TEST(VideoSource, MissingOrUndecodableFilesAreInputErrors) {
  EXPECT_EQ(VideoSource::Open("/nonexistent/clip.mp4", {}).error().message, "/nonexistent/clip.mp4: no such file");
  // A URL is not a missing file: it goes to FFmpeg (port 9 refuses at once).
  VideoSourceOptions live;
  live.live = true;
  const auto stream = VideoSource::Open("rtsp://127.0.0.1:9/x", live);
  ASSERT_FALSE(stream);
  EXPECT_EQ(stream.error().kind, ErrorKind::kInput);
  EXPECT_NE(stream.error().message.find("cannot open the stream"), std::string::npos) << stream.error().message;
  const fs::path dir = TempDir("garbage");
  const fs::path path = dir / "not_a_video.mp4";
  { std::FILE* f = std::fopen(path.c_str(), "wb"); std::fputs("hello", f); std::fclose(f); }
  EXPECT_EQ(VideoSource::Open(path.string(), {}).error().kind, ErrorKind::kInput);
  // FFmpeg's tty demuxer would play a text file as a video of its characters: a BVH saved as .txt or .bak
  // is refused and named.
  const fs::path bvh_text = dir / "take.bvh.bak";
  { std::FILE* f = std::fopen(bvh_text.c_str(), "wb"); std::fputs("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n", f); std::fclose(f); }
  EXPECT_EQ(VideoSource::Open(bvh_text.string(), {}).error().message,
            bvh_text.string() + ": is a text file, not a video (it looks like a BVH file: name it .bvh)");
  EXPECT_EQ(VideoSource::Open(path.string(), {}).error().message, path.string() + ": is a text file, not a video");
  // A sequence or a camera that is not there is named as such, not as an undecodable video.
  const auto sequence = VideoSource::Open((dir / "frame_%04d.png").string(), {});
  ASSERT_FALSE(sequence);
  EXPECT_EQ(sequence.error().kind, ErrorKind::kInput);
  EXPECT_NE(sequence.error().message.find("cannot read this image sequence"), std::string::npos)
      << sequence.error().message;
  const auto camera = VideoSource::Open("camera:97", {});
  ASSERT_FALSE(camera);
  EXPECT_EQ(camera.error().kind, ErrorKind::kInput);
  EXPECT_NE(camera.error().message.find("cannot open the camera"), std::string::npos) << camera.error().message;
  VideoSourceOptions bad;
  bad.max_frames = 0;
  EXPECT_EQ(VideoSource::Open(path.string(), bad).error().kind, ErrorKind::kUsage);
  fs::remove_all(dir);
}

// The shared clips: H.264 landscape, the portrait H.264 Pose2Sim clips, and the VP9 outdoor clip.
TEST(VideoSource, OpensTheSharedClips) {
  const fs::path data = fs::path(VID2RIG_SHARED_DIR) / "data";
  if (!fs::exists(data)) GTEST_SKIP() << "../shared absent: " << data;
  for (const auto& [clip, width, height] : {std::tuple{"synthetic/dribble.mp4", 640, 480},
                                            std::tuple{"video/pose2sim-balancing/cam01.mp4", 1080, 1920},
                                            std::tuple{"video/pose2sim-balancing/cam03.mp4", 1088, 1920},
                                            std::tuple{"video/two-people-outdoor.mp4", 1768, 994}}) {
    SCOPED_TRACE(clip);
    auto video = VideoSource::Open((data / clip).string(), {});
    ASSERT_TRUE(video.has_value()) << video.error().message;
    EXPECT_EQ(video->width(), width);
    EXPECT_EQ(video->height(), height);
    cv::Mat frame;
    ASSERT_TRUE(video->Read(&frame));
    EXPECT_EQ(frame.size(), cv::Size(width, height));
  }
}

}  // namespace
}  // namespace vid2rig
