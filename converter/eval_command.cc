// `vid2rig eval --truth T.json RESULT.bvh [RESULT_JOINTS.json] [--json]`: scores a conversion.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include <fmt/format.h>

#include "converter/commands.h"
#include "converter/eval.h"
#include "exporters/registry.h"

namespace vid2rig {
namespace fs = std::filesystem;

namespace {

struct EvalCommandOptions {
  std::string truth_path;
  std::vector<std::string> result_paths;
  bool json = false;
};

template <typename Reader>
auto ReadFileWith(const std::string& path, Reader reader) -> decltype(reader(std::declval<std::istream&>())) {
  if (auto status = CheckInputFile(path); !status) return std::unexpected(status.error());
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorKind::kInput, fmt::format("{}: cannot be opened for reading", path));
  auto value = reader(in);
  if (!value) return std::unexpected(WithContext(value.error(), path + ": "));
  return value;
}

Status RunEval(const EvalCommandOptions& options) {
  std::string bvh_path, joints_path;
  for (const std::string& path : options.result_paths) {
    const std::string extension = LowerCaseExtension(path);
    std::string* slot = extension == ".bvh" ? &bvh_path : extension == ".json" ? &joints_path : nullptr;
    if (!slot) return MakeError(ErrorKind::kUsage, fmt::format("{}: results are a .bvh and/or a joints .json", path));
    if (!slot->empty()) return MakeError(ErrorKind::kUsage, fmt::format("two {} results given", extension));
    *slot = path;
  }
  Expected<SynthTruth> truth = ReadFileWith(options.truth_path, ReadSynthTruth);
  if (!truth) return std::unexpected(truth.error());
  EvalResult result;
  if (!joints_path.empty()) {
    Expected<EvalResult> joints = ReadFileWith(joints_path, ReadJointsResult);
    if (!joints) return std::unexpected(joints.error());
    result = std::move(*joints);
  }
  if (!bvh_path.empty()) {
    // 3D always comes from the BVH when there is one: it is what an animator gets.
    Expected<EvalResult> bvh = ReadFileWith(bvh_path, ReadBvhResult);
    if (!bvh) return std::unexpected(bvh.error());
    result.joints_in_world_m = std::move(bvh->joints_in_world_m);
    result.fps = bvh->fps;
  }
  Expected<EvalReport> report = Evaluate(*truth, result);
  if (!report) return std::unexpected(report.error());
  if (report->frames_result != report->frames_truth) {
    // score.py's rule too, but a result cut short must not pass unnoticed for a good score.
    std::fputs(fmt::format("vid2rig: warning: the result has {} frames and the truth {}: only the first {} are scored\n",
                           report->frames_result, report->frames_truth,
                           std::min(report->frames_result, report->frames_truth)).c_str(), stderr);
  }
  const std::string text = options.json ? EvalReportJson(*report) + "\n" : EvalReportTable(*report);
  std::fputs(text.c_str(), stdout);
  return {};
}

}  // namespace

void AddEvalCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<EvalCommandOptions>();
  CLI::App* cmd = app.add_subcommand("eval", "Score a conversion (BVH and/or joints .json) against synthetic ground truth");
  cmd->add_option("--truth", options->truth_path, "Ground truth (.truth.json from vid2rig synth or data/synthetic)")
      ->required();
  cmd->add_option("RESULT", options->result_paths, "RESULT.bvh (3D) and/or RESULT_JOINTS.json (2D; 3D when no BVH)")
      ->required()
      ->expected(1, 2);
  cmd->add_flag("--json", options->json, "One line of JSON with score.py's keys instead of the table");
  cmd->footer("3D: MPJPE after aligning the hip centres and PA-MPJPE after the best similarity transform, over the "
              "14 tracked joints, from the BVH's forward kinematics. 2D: the paper's error rate |J - J'| / max(W, H) "
              "from the joints file's \"image\" (max over every 50th frame, as in its Table 1, and over all frames), "
              "PCK@2 %. Agrees with tools/score.py.");
  cmd->callback([options, exit_code] {
    const Status status = RunEval(*options);
    if (!status) std::fprintf(stderr, "vid2rig: %s\n", status.error().message.c_str());
    *exit_code = status ? 0 : ExitCode(status.error().kind);
  });
}

}  // namespace vid2rig
