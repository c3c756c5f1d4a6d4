#include <cstdio>

#include <fmt/format.h>

#include "converter/commands.h"
#include "exporters/registry.h"
#include "exporters/validator.h"

namespace vid2rig {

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

void AddValidateCommand(CLI::App& app, int* exit_code) {
  auto files = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand("validate", "Check .bvh, .gltf, .glb, .fbx and joints .json files; one line per defect");
  cmd->add_option("FILE", *files, "Files to check")->required();
  cmd->footer("Prints 'FILE: ok' or one 'FILE: defect' line per defect. Exit 0 when every file is clean, "
              "3 when any has a defect or cannot be read.");
  cmd->callback([files, exit_code] {
    int worst = 0;
    for (const std::string& file : *files) {
      Expected<std::vector<std::string>> defects = ValidateFile(file);
      if (!defects) {
        std::fprintf(stderr, "vid2rig: %s\n", defects.error().message.c_str());
        worst = std::max(worst, ExitCode(defects.error().kind));
        continue;
      }
      for (const std::string& defect : *defects) std::printf("%s: %s\n", file.c_str(), defect.c_str());
      if (defects->empty()) std::printf("%s: ok\n", file.c_str());
      if (!defects->empty()) worst = std::max(worst, ExitCode(ErrorKind::kInput));
    }
    *exit_code = worst;
  });
}

}  // namespace vid2rig
