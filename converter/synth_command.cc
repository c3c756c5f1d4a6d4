// stub: `vid2rig synth` is being written (issue 5).
#include "converter/commands.h"

namespace vid2rig {
void AddSynthCommand(CLI::App&, int*) {}
}  // namespace vid2rig
