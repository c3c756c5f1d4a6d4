// `vid2rig synth MOCAP -o CLIP.mp4 --truth CLIP.truth.json`: renders mocap as a monocular test video.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "converter/commands.h"
#include "converter/synth.h"
#include "exporters/atomic_file.h"
#include "exporters/registry.h"

namespace vid2rig {
namespace fs = std::filesystem;

namespace {

struct SynthCommandOptions {
  std::string mocap_path;
  std::string video_path;
  std::string truth_path;  // empty: beside the video, NAME.truth.json
  std::string camera = "ortho";
  std::string size = "640x480";
  std::string background_image_path;
  std::string background_plate_path;
  SynthOptions synth;
};

Status ParseSize(const std::string& text, SynthOptions* options) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X')) {
    return MakeError(ErrorKind::kUsage, fmt::format("--size '{}' is not WIDTHxHEIGHT (e.g. 640x480)", text));
  }
  options->width_px = w;
  options->height_px = h;
  return {};
}

// The codecs to try for a video file, best first, by its extension.
Expected<std::vector<int>> VideoCodecs(const fs::path& path) {
  const std::string extension = LowerCaseExtension(path);
  // H.264 where OpenCV's FFmpeg has it (sharper texture at the same size), else MPEG-4 part 2.
  if (extension == ".mp4" || extension == ".m4v" || extension == ".mov") {
    return std::vector<int>{cv::VideoWriter::fourcc('a', 'v', 'c', '1'), cv::VideoWriter::fourcc('m', 'p', '4', 'v')};
  }
  if (extension == ".avi") return std::vector<int>{cv::VideoWriter::fourcc('M', 'J', 'P', 'G')};
  return MakeError(ErrorKind::kUsage, fmt::format("{}: the video must be .mp4, .mov or .avi", path.string()));
}

// A file being written under a temporary name (WriteAtomically); messages name its destination.
struct PendingFile {
  fs::path temporary;
  fs::path destination;
};

Expected<cv::VideoWriter> OpenVideo(const PendingFile& file, const SynthOptions& options) {
  Expected<std::vector<int>> fourccs = VideoCodecs(file.destination);
  if (!fourccs) return std::unexpected(fourccs.error());
  cv::VideoWriter writer;
  for (int fourcc : *fourccs) {
    if (writer.open(file.temporary.string(), fourcc, options.fps, cv::Size(options.width_px, options.height_px))) break;
  }
  if (!writer.isOpened()) return MakeError(ErrorKind::kOutput, fmt::format("cannot write video {}", file.destination.string()));
  if (fourccs->size() == 1) writer.set(cv::VIDEOWRITER_PROP_QUALITY, 95);
  return writer;
}

Expected<cv::Mat> LoadBackground(const std::string& path, const SynthOptions& options) {
  if (path.empty()) return MakeRoomBackground(options);
  if (auto status = CheckInputFile(path); !status) return std::unexpected(status.error());
  cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) return MakeError(ErrorKind::kInput, fmt::format("{}: cannot read the background image", path));
  cv::resize(image, image, cv::Size(options.width_px, options.height_px), 0, 0, cv::INTER_AREA);
  return image;
}

// Renders the take to the video, its truth and (when plate.temporary is not empty) the empty scene.
Status RenderFiles(const Take& take, const SynthRenderer& renderer, const SynthOptions& options,
                   const PendingFile& video_file, const PendingFile& truth_file, const PendingFile& plate,
                   size_t* frames) {
  if (!plate.temporary.empty() && !cv::imwrite(plate.temporary.string(), renderer.BackgroundPlate())) {
    return MakeError(ErrorKind::kOutput, fmt::format("cannot write the background plate {}", plate.destination.string()));
  }
  Expected<cv::VideoWriter> video = OpenVideo(video_file, options);
  if (!video) return std::unexpected(video.error());
  SynthTruth truth = MakeSynthTruthHeader(options, renderer.camera());
  const SynthCamera& camera = renderer.camera();
  int frames_too_near = 0;  // perspective: the subject walked up to (or past) the camera
  const Status rendered = RenderSynthTake(take, renderer, [&](const SynthFrame& frame) -> Status {
    video->write(frame.image_bgr);
    bool too_near = false;
    for (const glm::vec3& joint : frame.joints_in_world_m) {
      too_near = too_near || (camera.kind == SynthCameraKind::kPerspective &&
                              camera.distance_m - camera.CameraFromWorld(glm::dvec3(joint)).z < 0.5);
    }
    frames_too_near += too_near ? 1 : 0;
    truth.joints_in_image_px.push_back(frame.joints_in_image_px);
    truth.joints_in_world_m.push_back(frame.joints_in_world_m);
    return {};
  });
  video->release();
  if (!rendered) return rendered;
  // The writer reports no errors: read the count back (a full disk truncates the file).
  const cv::VideoCapture check(video_file.temporary.string(), cv::CAP_FFMPEG);
  const auto written = static_cast<size_t>(std::max(0.0, check.get(cv::CAP_PROP_FRAME_COUNT)));
  if (written != truth.joints_in_world_m.size()) {
    return MakeError(ErrorKind::kOutput, fmt::format("cannot write video {}: {} of {} frames written (disk full?)",
                                                     video_file.destination.string(), written,
                                                     truth.joints_in_world_m.size()));
  }
  if (frames_too_near > 0) {
    std::fprintf(stderr, "vid2rig: warning: in %d frames the subject is within 0.5 m of the camera (or behind it); "
                         "use a larger --distance or --frames\n", frames_too_near);
  }
  const std::string truth_name = truth_file.destination.string();
  std::ofstream out(truth_file.temporary);
  if (!out) return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}", truth_name));
  if (auto status = WriteSynthTruth(truth, out); !status) return std::unexpected(WithContext(status.error(), truth_name + ": "));
  out.close();
  if (!out) return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}", truth_name));
  *frames = truth.joints_in_world_m.size();
  return {};
}

// An output naming an input (the mocap or the background image) would destroy it.
Status RefuseOverwritingInputs(const SynthCommandOptions& command, const std::vector<fs::path>& outputs) {
  for (const std::string& input : {command.mocap_path, command.background_image_path}) {
    if (input.empty()) continue;
    for (const fs::path& output : outputs) {
      if (SameFile(input, output)) {
        return MakeError(ErrorKind::kUsage, fmt::format("{} is both an input and an output", output.string()));
      }
    }
  }
  return {};
}

Status RunSynth(SynthCommandOptions& command) {
  SynthOptions& options = command.synth;
  if (auto status = ParseSize(command.size, &options); !status) return status;
  options.camera = command.camera == "perspective" || command.camera == "persp" ? SynthCameraKind::kPerspective
                                                                                : SynthCameraKind::kOrtho;
  if (auto status = options.Check(); !status) return status;
  const fs::path video_path(command.video_path);
  const fs::path truth_path = command.truth_path.empty()
                                  ? fs::path(video_path).replace_extension(".truth.json")
                                  : fs::path(command.truth_path);

  std::string note;
  Expected<Take> mocap = ImportFile(command.mocap_path, ImportOptions{}, &note);
  if (!mocap) return std::unexpected(mocap.error());
  if (options.skip_frames < 0) options.skip_frames = LeadingReferenceFrames(*mocap);  // to report it
  Expected<Take> take = MakeSynthTake(*mocap, options);
  if (!take) return std::unexpected(WithContext(take.error(), command.mocap_path + ": "));
  Expected<cv::Mat> background = LoadBackground(command.background_image_path, options);
  if (!background) return std::unexpected(background.error());
  if (auto codecs = VideoCodecs(video_path); !codecs) return std::unexpected(codecs.error());

  // The video, the truth and the plate are written under temporary names and renamed into place together
  // only when all three succeeded (WriteAtomically), so a failure leaves no partial file and keeps the old
  // ones.
  const fs::path plate_path(command.background_plate_path);
  std::vector<fs::path> outputs = {video_path, truth_path};
  if (!plate_path.empty()) outputs.push_back(plate_path);
  if (auto status = RefuseOverwritingInputs(command, outputs); !status) return status;
  if (!plate_path.empty() && !cv::haveImageWriter(plate_path.string())) {
    return MakeError(ErrorKind::kUsage, fmt::format("{}: the plate must be an image (.png)", plate_path.string()));
  }
  const SynthRenderer renderer(options, *background);
  size_t frames = 0;
  const Status written = WriteAtomically(outputs, [&](std::span<const fs::path> temporaries) -> Status {
    const PendingFile plate = plate_path.empty() ? PendingFile{} : PendingFile{temporaries[2], plate_path};
    try {
      return RenderFiles(*take, renderer, options, {temporaries[0], video_path}, {temporaries[1], truth_path}, plate,
                         &frames);
    } catch (const cv::Exception& e) {
      return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: {}", video_path.string(), e.err));
    }
  });
  if (!written) return written;
  // After the outputs, so that a failed run says one line.
  if (!note.empty()) std::fprintf(stderr, "vid2rig: note: %s: %s\n", command.mocap_path.c_str(), note.c_str());
  std::printf("%s: %zu frames %dx%d at %g fps (%d start, %d blend, mocap frames skipped: %d); truth %s\n",
              video_path.string().c_str(), frames, options.width_px, options.height_px, options.fps,
              options.hold_frames, options.blend_frames, options.skip_frames, truth_path.string().c_str());
  return {};
}

}  // namespace

void AddSynthCommand(CLI::App& app, int* exit_code) {
  auto command = std::make_shared<SynthCommandOptions>();
  SynthOptions& o = command->synth;
  CLI::App* cmd = app.add_subcommand("synth", "Render a mocap file (.bvh .glb .gltf .fbx) as a monocular video with ground truth");
  cmd->add_option("MOCAP", command->mocap_path, "Mocap of a known rig (CMU, Mixamo, Bandai, iClone, body model)")->required();
  cmd->add_option("-o,--output", command->video_path, "Video to write (.mp4, .mov or .avi)")->required();
  cmd->add_option("--truth", command->truth_path, "Ground-truth JSON to write (default: beside the video, .truth.json)");
  cmd->add_option("--camera", command->camera, "Camera model")->check(CLI::IsMember({"ortho", "perspective", "persp"}))->capture_default_str();
  cmd->add_option("--distance", o.distance_m, "Perspective: camera distance, metres")->capture_default_str();
  cmd->add_option("--yaw", o.yaw_deg, "Camera turned round the subject, degrees (0 = from the front)")->capture_default_str();
  cmd->add_option("--size", command->size, "Video size WIDTHxHEIGHT")->capture_default_str();
  cmd->add_option("--noise", o.noise_sigma, "Sensor noise, std in 8-bit levels")->capture_default_str();
  cmd->add_option("--arm-angle", o.arm_angle_deg, "Start pose: arms from the body, degrees (10 hanging, 90 T-pose)")->capture_default_str();
  cmd->add_option("--hold", o.hold_frames, "Frames of the symmetric standing start pose")->capture_default_str();
  cmd->add_option("--blend", o.blend_frames, "Frames blending the start pose into the mocap")->capture_default_str();
  cmd->add_option("--skip", o.skip_frames,
                  "Mocap frames to drop first; -1 drops a leading reference pose (CMU's T-pose frame)")
      ->capture_default_str();
  cmd->add_option("--fps", o.fps, "Output frame rate (the mocap is resampled)")->capture_default_str();
  cmd->add_option("--frames", o.max_frames, "Write at most this many frames (0 = all)")->capture_default_str();
  cmd->add_option("--seed", o.seed, "Seed of textures, room and noise")->capture_default_str();
  cmd->add_option("--subject-height", o.subject_height_m, "The figure's standing height, metres")->capture_default_str();
  cmd->add_option("--background-image", command->background_image_path, "Use this image as the static background");
  cmd->add_option("--background-plate", command->background_plate_path, "Also write the empty scene (with noise) here, e.g. PLATE.png");
  cmd->callback([command, exit_code] {
    const Status status = RunSynth(*command);
    if (!status) std::fprintf(stderr, "vid2rig: %s\n", status.error().message.c_str());
    *exit_code = status ? 0 : ExitCode(status.error().kind);
  });
}

}  // namespace vid2rig
