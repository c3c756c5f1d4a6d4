// converter/main.cc — the vid2rig program: parses the command line and maps errors to exit codes.
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "converter/convert_command.h"
#include "exporters/registry.h"
#include "exporters/validator.h"

namespace {

using namespace vid2rig;

std::string FormatsHelp() {
  std::string text = "Output formats (chosen by each -o extension):\n";
  for (const ExporterEntry& e : Exporters()) {
    text += fmt::format("  {:<6} {:<6} {}{}\n", e.id, e.extension, e.description, e.experimental ? " [experimental]" : "");
  }
  text += "Input formats:\n";
  for (const ImporterEntry& e : Importers()) text += fmt::format("  {:<6} {:<6} {}\n", e.id, e.extension, e.description);
  text += "Exit codes: 0 ok, 1 internal error, 2 usage, 3 bad input, 4 no person found, 5 output not written.\n";
  return text;
}

int Fail(const Error& error) {
  std::fprintf(stderr, "vid2rig: %s\n", error.message.c_str());
  return ExitCode(error.kind);
}

int RunValidate(const std::vector<std::string>& files) {
  int worst = 0;
  for (const std::string& file : files) {
    Expected<std::vector<std::string>> defects = ValidateFile(file);
    if (!defects) {
      std::fprintf(stderr, "vid2rig: %s\n", defects.error().message.c_str());
      worst = std::max(worst, ExitCode(defects.error().kind));
      continue;
    }
    for (const std::string& defect : *defects) std::printf("%s: %s\n", file.c_str(), defect.c_str());
    if (!defects->empty()) {
      worst = std::max(worst, ExitCode(ErrorKind::kInput));
    } else {
      std::printf("%s: ok\n", file.c_str());
    }
  }
  return worst;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vid2rig: monocular video or mocap files to animated rigs (BVH, glTF, FBX)", "vid2rig"};
  app.footer(FormatsHelp());
  app.require_subcommand(1);
  app.set_version_flag("--version", "vid2rig 0.1.0");

  ConvertOptions convert;
  CLI::App* convert_cmd = app.add_subcommand("convert", "Convert a video or a mocap file (.bvh .glb .gltf .json) to rigs");
  convert_cmd->footer(FormatsHelp());
  convert_cmd->add_option("INPUT", convert.input, "Input: .bvh, .glb, .gltf or a joints .json (video: coming)")->required();
  convert_cmd->add_option("-o,--output", convert.outputs, "Output file; repeat for several. Format from the extension");
  convert_cmd->add_option("--joints", convert.joints_path, "Also write the per-frame joints file (JSON) here");
  convert_cmd->add_option("--subject-height", convert.subject_height_m, "Subject's standing height in metres (video scale)")
      ->capture_default_str();
  convert_cmd->add_option("--fps", convert.fps, "Override the input's frame rate (frames per second)");
  convert_cmd->add_option("--input-scale", convert.metres_per_unit,
                          "BVH input: metres per file unit (default: guessed from the figure's height)");
  convert_cmd->add_flag("!--keep-up-axis", convert.fix_up_axis, "BVH input: do not turn Z-up rigs to Y up");
  convert_cmd->add_flag("--body-model", convert.to_body_model,
                        "Mocap input: map it onto the 16-joint body model (CMU, Mixamo, Bandai, iClone rigs)");
  convert_cmd->add_flag("!--no-mesh", convert.body_mesh, "glTF/FBX: write joints only, without the skinned body mesh");
  convert_cmd->add_option("--blender", convert.blender_path, "FBX: Blender executable (default: $VID2RIG_BLENDER, then PATH)");
  convert_cmd->add_option("--facing", convert.facing, "Video: which way the subject faces the camera")
      ->check(CLI::IsMember({"front", "back", "auto"}))
      ->capture_default_str();
  convert_cmd->add_option("--background", convert.background_path, "Video: clean background plate image");

  std::vector<std::string> validate_files;
  CLI::App* validate_cmd = app.add_subcommand("validate", "Check .bvh, .gltf, .glb and joints .json files; one line per defect");
  validate_cmd->add_option("FILE", validate_files, "Files to check")->required();
  validate_cmd->footer("Exit code 0 when every file is clean, 3 when any has a defect.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "vid2rig: %s (see vid2rig --help)\n", e.what());
    return ExitCode(ErrorKind::kUsage);
  }
  if (*convert_cmd) {
    if (auto status = RunConvert(convert); !status) return Fail(status.error());
    return 0;
  }
  if (*validate_cmd) return RunValidate(validate_files);
  return ExitCode(ErrorKind::kUsage);
}
