// exporters/units.h — bringing foreign rigs to the contract's metres and Y up.
#pragma once

#include <string>
#include <string_view>

#include "exporters/export_options.h"
#include "skeleton/animation.h"

namespace vid2rig {

// Axis along which the rest pose stands: 1 for Y, 2 for Z (the larger rest extent of the two; X is the
// lateral axis in both conventions, so it is never "up").
int GuessUpAxis(const Skeleton& skeleton);

struct UnitGuess {
  double metres_per_unit;
  std::string_view name;  // "metres", "CMU units (1/0.45 in)", "inches", "centimetres", "millimetres"
};
// Guesses the file unit from the rest figure's height along `up_axis` (end sites included), assuming an
// adult-sized figure; see docs/formats.md for the bands.
UnitGuess GuessUnits(const Skeleton& skeleton, int up_axis);

// Scales to metres (options.metres_per_unit, or the guess) and turns Z up to Y up (options.fix_up_axis).
// `note`, when given, says what was guessed (empty for metres and Y up): a user whose 95 cm child was read
// as inches has to be told, to pass --input-scale.
Status NormalizeUnits(const ImportOptions& options, Take* take, std::string* note = nullptr);

}  // namespace vid2rig
