#include "exporters/units.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <glm/gtc/constants.hpp>

#include "skeleton/forward_kinematics.h"

namespace vid2rig {

int GuessUpAxis(const Skeleton& skeleton) {
  const glm::vec3 extent = RestExtentM(skeleton);
  return extent.z > extent.y ? 2 : 1;
}

UnitGuess GuessUnits(const Skeleton& skeleton, int up_axis) {
  const double height = RestExtentM(skeleton)[up_axis];
  // An adult figure is 1.4-2.0 m tall: each band below maps that range in one unit.
  if (height < 5) return {1.0, "metres"};
  if (height < 45) return {0.0254 / 0.45, "CMU units (1/0.45 in)"};  // CMU ASF/cgspeed: ~30 units tall
  if (height < 100) return {0.0254, "inches"};
  if (height < 500) return {0.01, "centimetres"};
  return {0.001, "millimetres"};
}

Status NormalizeUnits(const ImportOptions& options, Take* take, std::string* note) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "metres per unit must be positive");
  const int up_axis = options.fix_up_axis ? GuessUpAxis(take->skeleton) : 1;
  const UnitGuess guess = GuessUnits(take->skeleton, up_axis);
  const double scale = options.metres_per_unit > 0 ? options.metres_per_unit : guess.metres_per_unit;
  if (note) {
    note->clear();
    if (options.metres_per_unit <= 0 && guess.metres_per_unit != 1.0) {  // metres: nothing surprising
      *note = fmt::format("the file states no unit: read as {}, since its figure is {:.3g} units tall "
                          "(--input-scale sets the metres per unit)", guess.name, RestExtentM(take->skeleton)[up_axis]);
    }
    if (up_axis == 2) *note += std::string(note->empty() ? "" : "; ") + "Z up, turned to Y up (--keep-up-axis keeps it)";
  }
  // Z up -> Y up: a -90° turn about X takes +Z to +Y and -Y (the usual Z-up "front") to +Z.
  const glm::quat world_rotation = up_axis == 2 ? glm::angleAxis(-glm::half_pi<float>(), glm::vec3(1, 0, 0))
                                                : glm::identity<glm::quat>();
  TransformWorld(world_rotation, static_cast<float>(scale), take);
  return {};
}

}  // namespace vid2rig
