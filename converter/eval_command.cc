// stub: `vid2rig eval` is being written (issue 5).
#include "converter/commands.h"

namespace vid2rig {
void AddEvalCommand(CLI::App&, int*) {}
}  // namespace vid2rig
