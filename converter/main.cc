// converter/main.cc — the vid2rig program: the table of subcommands and the mapping of CLI errors.
#include <cstdio>
#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "converter/commands.h"
#include "exporters/signal_cleanup.h"
#include "skeleton/status.h"

namespace {

// Our errors are one line each; OpenCV's and FFmpeg's own console noise would bury them. Set
// VID2RIG_DEBUG=1 to see it. GStreamer is skipped: FFmpeg decodes every file we accept, and
// GStreamer's fallback attempt on a bad file only adds warnings.
void QuietenVideoLibraries() {
  if (std::getenv("VID2RIG_DEBUG")) return;
  setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", /*overwrite=*/0);  // AV_LOG_QUIET
  setenv("OPENCV_VIDEOIO_PRIORITY_GSTREAMER", "0", 0);
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace vid2rig;
  QuietenVideoLibraries();
  RemoveTemporariesOnSignal();  // Ctrl-C during a write leaves no hidden temporaries
  CLI::App app{"vid2rig: monocular video or mocap files to animated rigs (BVH, glTF, FBX)", "vid2rig"};
  app.footer(FormatsHelp());
  app.require_subcommand(1);
  app.set_version_flag("--version", "vid2rig 0.1.0");
  int exit_code = 0;
  AddConvertCommand(app, &exit_code);
  AddValidateCommand(app, &exit_code);
  AddSynthCommand(app, &exit_code);
  AddEvalCommand(app, &exit_code);
  // CLI11 reads an unknown first word as a missing subcommand ("A subcommand is required"): name it.
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CLI::App* command : app.get_subcommands({})) {
      known = known || command->check_name(argv[1]);
      names += (names.empty() ? "" : ", ") + command->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "vid2rig: unknown command '%s' (use %s; see vid2rig --help)\n", argv[1], names.c_str());
      return ExitCode(ErrorKind::kUsage);
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "vid2rig: %s (see vid2rig --help)\n", e.what());
    return ExitCode(ErrorKind::kUsage);
  }
  return exit_code;
}
