#include "converter/convert_command.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string_view>
#include <filesystem>

#include <fmt/format.h>
#include <unistd.h>

#include "converter/commands.h"
#include "converter/video_pipeline.h"
#include "converter/video_source.h"
#include "exporters/atomic_file.h"
#include "exporters/registry.h"
#include "skeleton/retarget.h"

namespace vid2rig {
namespace fs = std::filesystem;

namespace {

// Every output with the exporter that will write it, resolved before any work is done.
Expected<std::vector<ExportTarget>> PlanOutputs(const ConvertOptions& options) {
  std::vector<ExportTarget> plan;
  for (const std::string& output : options.outputs) {
    const fs::path path(output);
    const ExporterEntry* exporter = FindExporterByExtension(path.extension().string());
    if (!exporter) {
      return MakeError(ErrorKind::kUsage, fmt::format("{}: unknown output format '{}' (use .bvh, .glb, .gltf, .fbx or .json)",
                                                      output, path.extension().string()));
    }
    plan.push_back({exporter, path});
  }
  if (!options.joints_path.empty()) plan.push_back({FindExporter("joints"), fs::path(options.joints_path)});
  // Checked where each output lands (a symlink's target), before the input is read.
  std::vector<fs::path> targets;
  for (size_t i = 0; i < plan.size(); ++i) {
    Expected<fs::path> target = WrittenPath(plan[i].path);
    if (!target) return std::unexpected(target.error());
    targets.push_back(*target);
    for (size_t k = 0; k < i; ++k) {
      if (SameFile(targets[i], targets[k])) {
        return MakeError(ErrorKind::kUsage, fmt::format("{} is given as an output twice", plan[i].path.string()));
      }
    }
    std::error_code ec;
    if (SameFile(targets[i], options.input)) {
      return MakeError(ErrorKind::kUsage, fmt::format("{} is both input and output", plan[i].path.string()));
    }
    const fs::path directory = targets[i].has_parent_path() ? targets[i].parent_path() : fs::path(".");
    if (!fs::is_directory(directory, ec)) {
      return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: folder {} does not exist",
                                                       plan[i].path.string(), directory.string()));
    }
    if (!CanCreateFilesIn(directory)) {
      return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: folder {} takes no new files (permissions, "
                                                       "or a read-only file system)", plan[i].path.string(),
                                                       directory.string()));
    }
  }
  return plan;
}

// Anything that is not a mocap format we read goes to the video pipeline (FFmpeg decodes the rest).
bool IsMocapPath(const fs::path& path) { return FindImporterByExtension(path.extension().string()) != nullptr; }

// `note`: what was guessed about the file's units and axes (ImportFile), for the user.
Expected<Take> ReadMocap(const ConvertOptions& options, std::string* note) {
  ImportOptions import_options;
  import_options.metres_per_unit = options.metres_per_unit;
  import_options.fix_up_axis = options.fix_up_axis;
  Expected<Take> take = ImportFile(options.input, import_options, note);
  if (take && options.to_body_model) {
    take = RetargetToBodyModel(*take);
    if (!take) return std::unexpected(WithContext(take.error(), options.input + ": "));
  }
  return take;
}

// On a terminal, one line that says what the pipeline is doing, redrawn at most five times a second and
// cleared before anything else is printed; in a pipe or a log, nothing (a line per frame would swamp it).
class ProgressLine {
 public:
  explicit ProgressLine(bool on) : on_(on) {}
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;
  ~ProgressLine() { Clear(); }

  void Show(std::string_view stage, int64_t done, int64_t total) {
    if (!on_) return;
    const auto now = std::chrono::steady_clock::now();
    const bool last = total > 0 && done >= total;
    if (shown_ && stage == stage_ && !last && now - drawn_ < std::chrono::milliseconds(200)) return;
    drawn_ = now, stage_ = stage, shown_ = true;
    // A container's frame count is an estimate: never "frame 76 of 75".
    const std::string count = total > 0 ? fmt::format(": frame {} of {}", done, std::max(done, total))
                              : total < 0 ? fmt::format(": frame {}", done) : std::string();
    std::fprintf(stderr, "\rvid2rig: %.*s%s\033[K", static_cast<int>(stage.size()), stage.data(), count.c_str());
    std::fflush(stderr);
  }
  void Clear() {
    if (shown_) std::fputs("\r\033[K", stderr), std::fflush(stderr);
    shown_ = false;
  }

 private:
  bool on_;
  bool shown_ = false;
  std::string stage_;
  std::chrono::steady_clock::time_point drawn_;
};

// Runs the vision pipeline and tells the user on stderr what it decided (method, first frame, facing).
Expected<Take> ReadVideo(const ConvertOptions& options) {
  VideoConvertOptions video;
  video.input = options.input;
  video.subject_height_m = options.subject_height_m;
  video.facing = options.facing;
  video.background_path = options.background_path;
  video.video.fps_override = options.fps;
  video.video.max_frames = options.max_frames;
  video.video.max_dimension_px = options.max_dimension_px;
  video.video.live = options.live;
  if (options.smoothing == "none") video.smoothing.method = SmoothingMethod::kNone;
  if (options.smoothing == "oneeuro") video.smoothing.method = SmoothingMethod::kOneEuro;
  if (options.smoothing == "butterworth") video.smoothing.method = SmoothingMethod::kButterworth;
  if (options.smooth_cutoff_hz) video.smoothing.cutoff_hz = *options.smooth_cutoff_hz;
  const char* term = std::getenv("TERM");  // a dumb terminal cannot clear a line
  ProgressLine progress(isatty(STDERR_FILENO) == 1 && term && std::string_view(term) != "dumb");
  video.progress = [&progress](std::string_view stage, int64_t done, int64_t total) { progress.Show(stage, done, total); };
  VideoConvertReport report;
  Expected<Take> take = ConvertVideo(video, &report);
  progress.Clear();
  if (!take) return take;
  std::string facing = std::string(FacingName(report.facing));
  if (options.facing == "auto") {
    facing += report.facing_decided ? fmt::format(" (auto: {})", report.facing_cue)
                                    : " (auto: no clear face evidence, assumed front as the paper does; use --facing)";
  }
  std::fprintf(stderr, "vid2rig: %d frames; segmentation: %s; first frame: %d; facing: %s\n", report.frames,
               report.segmentation_method.c_str(), report.first_frame, facing.c_str());
  if (!report.background_note.empty()) std::fprintf(stderr, "vid2rig: note: %s\n", report.background_note.c_str());
  if (report.max_people > 1) {
    std::fprintf(stderr, "vid2rig: note: %d people in view; following the largest\n", report.max_people);
  }
  for (const std::string& warning : report.warnings) std::fprintf(stderr, "vid2rig: warning: %s\n", warning.c_str());
  return take;
}

}  // namespace

Status ConvertOptions::Check() const {
  if (input.empty()) return MakeError(ErrorKind::kUsage, "no input file given");
  if (outputs.empty() && joints_path.empty()) {
    return MakeError(ErrorKind::kUsage, "no output given: add -o OUT.bvh, -o OUT.glb, ... or --joints OUT.json");
  }
  const auto typed = [this](std::string_view option) { return std::find(given.begin(), given.end(), option) != given.end(); };
  // An option that nothing in this run reads (not the input; for an output option, no output) is refused
  // rather than ignored, and before Check() looks at its value: a user who gives a plate or a unit scale
  // expects it to change the result. `readers` lists the inputs that read it ("video" or importer ids) or,
  // for an output option, the exporters that do (ids).
  struct Reader { std::string_view option, readers, description; bool output = false; };
  constexpr Reader kReaders[] = {
      {"--facing", "video", "video"}, {"--background", "video", "video"}, {"--max-frames", "video", "video"},
      {"--max-size", "video", "video"}, {"--live", "video", "video"}, {"--smooth", "video", "video"},
      {"--smooth-cutoff", "video", "video"},
      {"--input-scale", "bvh glb gltf fbx", "BVH, glTF and FBX"},  // metres per file unit
      {"--keep-up-axis", "bvh", "BVH"},                    // only BVH has no fixed up axis
      {"--body-model", "bvh glb gltf fbx", "BVH, glTF and FBX"},  // a joints file is the body model already
      // Scales a video; recorded in the joints file of a rig (which carries no height). A joints file has
      // its own.
      {"--subject-height", "video bvh glb gltf fbx", "video, BVH, glTF and FBX"},
      {"--no-mesh", "glb gltf fbx", "glTF and FBX", true},  // BVH and joints files have no mesh
      {"--blender", "fbx", "FBX", true},
  };
  const ImporterEntry* importer = FindImporterByExtension(fs::path(input).extension().string());
  if (importer && IsUrl(input)) {
    return MakeError(ErrorKind::kUsage, fmt::format("{}: a mocap file is read from disk, not from a URL (only video "
                                                    "streams are): download it first", input));
  }
  const std::string input_kind = fmt::format(" {} ", importer ? importer->id : std::string_view("video"));
  std::vector<std::string> output_kinds;
  bool outputs_known = true;  // else RunConvert names the unknown format, which is the real mistake
  for (const std::string& output : outputs) {
    const ExporterEntry* exporter = FindExporterByExtension(fs::path(output).extension().string());
    if (exporter) output_kinds.push_back(fmt::format(" {} ", exporter->id));
    outputs_known &= exporter != nullptr;
  }
  for (const Reader& reader : kReaders) {
    if (!typed(reader.option)) continue;
    const std::string readers = fmt::format(" {} ", reader.readers);
    const auto reads = [&](const std::string& kind) { return readers.find(kind) != std::string::npos; };
    if (!reader.output && !reads(input_kind)) {
      return MakeError(ErrorKind::kUsage, fmt::format("{} is read only for {} input, not for {}", reader.option,
                                                      reader.description, input));
    }
    if (reader.output && outputs_known && std::none_of(output_kinds.begin(), output_kinds.end(), reads)) {
      return MakeError(ErrorKind::kUsage, fmt::format("{} is read only for {} output, and no -o names one", reader.option,
                                                      reader.description));
    }
  }
  if (typed("--subject-height") && to_body_model) {
    return MakeError(ErrorKind::kUsage, "--subject-height is not read with --body-model, which measures the rig's height");
  }
  if (!(subject_height_m >= 0.5 && subject_height_m <= 2.6)) {
    return MakeError(ErrorKind::kUsage, fmt::format("--subject-height {} m is not a human height (0.5-2.6 m)", subject_height_m));
  }
  if (fps != 0 || typed("--fps")) {
    if (auto status = CheckFpsOption(fps); !status) return status;
  }
  if (max_frames < 2) return MakeError(ErrorKind::kUsage, "--max-frames must be at least 2");
  if (max_dimension_px < 16) return MakeError(ErrorKind::kUsage, "--max-size must be at least 16 pixels");
  // Up to a kilometre per unit: more is no rig, and would overflow the offsets into infinities.
  constexpr double kMaxMetresPerUnit = 1000;
  if (metres_per_unit < 0 || !(metres_per_unit <= kMaxMetresPerUnit) || (typed("--input-scale") && metres_per_unit == 0)) {
    return MakeError(ErrorKind::kUsage, fmt::format("--input-scale {} must be positive and at most {} (metres per file unit)",
                                                    metres_per_unit, kMaxMetresPerUnit));
  }
  if (!joints_path.empty() && FindExporterByExtension(fs::path(joints_path).extension().string()) != FindExporter("joints")) {
    return MakeError(ErrorKind::kUsage, fmt::format("--joints {}: the joints file is JSON and must end in .json", joints_path));
  }
  if (smoothing != "butterworth" && smoothing != "oneeuro" && smoothing != "none") {
    return MakeError(ErrorKind::kUsage, "--smooth must be butterworth, oneeuro or none");
  }
  if (smooth_cutoff_hz) {
    if (smoothing != "butterworth") {
      return MakeError(ErrorKind::kUsage, "--smooth-cutoff is the Butterworth filter's; it needs --smooth butterworth");
    }
    // Below 0.1 Hz a filter's memory outlasts any clip; above about 0.39 x the frame rate it filters nothing
    // (ButterworthMaxCutoffHz), which at --fps's limit of 1000 is about 393 Hz.
    if (!(*smooth_cutoff_hz >= 0.1 && *smooth_cutoff_hz <= 400)) {
      return MakeError(ErrorKind::kUsage, fmt::format("--smooth-cutoff {} Hz must be within 0.1-400 Hz", *smooth_cutoff_hz));
    }
  }
  if (facing != "auto" && facing != "front" && facing != "back") {
    return MakeError(ErrorKind::kUsage, "--facing must be front, back or auto");
  }
  return {};
}

Status RunConvert(const ConvertOptions& options) {
  if (auto status = options.Check(); !status) return status;
  Expected<std::vector<ExportTarget>> plan = PlanOutputs(options);
  if (!plan) return std::unexpected(plan.error());
  std::string note;
  Expected<Take> take = IsMocapPath(options.input) ? ReadMocap(options, &note) : ReadVideo(options);
  if (!take) return std::unexpected(take.error());
  if (options.fps > 0) take->animation.fps = options.fps;
  if (take->subject_height_m <= 0) take->subject_height_m = options.subject_height_m;
  if (take->animation.frame_count == 0) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: has no frames to convert", options.input));
  }
  ExportOptions export_options;
  export_options.body_mesh = options.body_mesh;
  export_options.blender_path = options.blender_path;
  // All outputs or none: a failed FBX export must not leave the run's BVH over the user's old one.
  if (auto status = ExportFiles(*plan, *take, export_options); !status) return status;
  // After the outputs, so that a failed run says one line.
  if (!note.empty()) std::fprintf(stderr, "vid2rig: note: %s: %s\n", options.input.c_str(), note.c_str());
  return {};
}

void AddConvertCommand(CLI::App& app, int* exit_code) {
  auto convert = std::make_shared<ConvertOptions>();
  CLI::App* cmd = app.add_subcommand("convert", "Convert a video or a mocap file (.bvh .glb .gltf .fbx .json) to rigs");
  cmd->footer(FormatsHelp());
  cmd->add_option("INPUT", convert->input, "Input: a video, .bvh, .glb, .gltf, .fbx or a joints .json")->required();
  // One file per -o: a vector option would otherwise take every later word, so `-o out.glb takes/*.bvh`
  // would turn the inputs into outputs and overwrite them.
  cmd->add_option("-o,--output", convert->outputs, "Output file; repeat -o for several. Format from the extension")
      ->allow_extra_args(false);
  cmd->add_option("--joints", convert->joints_path, "Also write the per-frame joints file (JSON) here");
  cmd->add_option("--subject-height", convert->subject_height_m,
                  "Subject's standing height in metres (scales a video; recorded in a rig's joints file)")
      ->capture_default_str();
  cmd->add_option("--fps", convert->fps, "Override the input's frame rate (frames per second)");
  cmd->add_option("--input-scale", convert->metres_per_unit,
                  "BVH, glTF and FBX input: metres per file unit (default: BVH guessed from the figure's height, glTF 1, "
                  "FBX its own UnitScaleFactor)");
  cmd->add_flag("!--keep-up-axis", convert->fix_up_axis, "BVH input: do not turn Z-up rigs to Y up");
  cmd->add_flag("--body-model", convert->to_body_model,
                "Mocap input: map it onto the 16-joint body model (CMU, Mixamo, Bandai, iClone rigs)");
  cmd->add_flag("!--no-mesh", convert->body_mesh, "glTF/FBX: write joints only, without the skinned body mesh");
  cmd->add_option("--blender", convert->blender_path, "FBX: Blender executable (default: $VID2RIG_BLENDER, then PATH)");
  cmd->add_option("--facing", convert->facing, "Video: which way the subject faces the camera")
      ->check(CLI::IsMember({"front", "back", "auto"}))
      ->capture_default_str();
  cmd->add_option("--background", convert->background_path, "Video: clean background plate image");
  cmd->add_option("--max-frames", convert->max_frames, "Video: the most frames to read (longer clips are refused)")
      ->capture_default_str();
  cmd->add_option("--max-size", convert->max_dimension_px, "Video: the largest frame width or height accepted, pixels")
      ->capture_default_str();
  cmd->add_flag("--live", convert->live,
                "Video: read the input once, as it comes (a network stream or a pipe; camera:N always is)");
  cmd->add_option("--smooth", convert->smoothing,
                  "Video: joint-track smoothing: butterworth (zero-lag, offline), oneeuro (streaming) or none")
      ->check(CLI::IsMember({"butterworth", "oneeuro", "none"}))
      ->capture_default_str();
  cmd->add_option("--smooth-cutoff", convert->smooth_cutoff_hz,
                  "Video, butterworth: the filter's cutoff in Hz, 0.1-400 (default 6; none above ~0.39 x the frame rate)");
  cmd->callback([convert, cmd, exit_code] {
    for (const CLI::Option* option : cmd->get_options()) {
      if (option->count() > 0 && !option->get_lnames().empty()) convert->given.push_back("--" + option->get_lnames()[0]);
    }
    const Status status = RunConvert(*convert);
    if (!status) std::fprintf(stderr, "vid2rig: %s\n", status.error().message.c_str());
    *exit_code = status ? 0 : ExitCode(status.error().kind);
  });
}

}  // namespace vid2rig
