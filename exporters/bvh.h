// exporters/bvh.h — Biovision Hierarchy writer, reader and structural validator.
#pragma once

#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "exporters/export_options.h"
#include "skeleton/animation.h"

namespace vid2rig {

// Writes the take as BVH: HIERARCHY with the skeleton's rest offsets (the rest pose: a T-pose for the
// body model), root channels "Xposition Yposition Zposition Zrotation Xrotation Yrotation", every other
// joint "Zrotation Xrotation Yrotation" (degrees, continuous between frames), plus
// "Xposition Yposition Zposition" first on joints whose translations are animated. The root OFFSET is
// written as 0 so Blender (channels absolute) and offset+channel readers agree. One line per frame.
Status WriteBvh(const Take& take, const ExportOptions& options, std::ostream& out);

// Reads any BVH seen in the wild: one or more ROOTs (extra roots are refused with a clear message),
// any channel order, position channels on any joint, End Sites, CRLF, tabs. Values are in file units:
// metres_per_unit and up-axis fixing are applied by the caller (NormalizeUnits), not here.
Expected<Take> ReadBvh(std::istream& in, const ImportOptions& options);

// Structural check, one human-readable line per defect (empty = clean): channel counts and values per
// frame line, frame count vs "Frames:", positive Frame Time, finite values, balanced braces. The options
// are not used (the format table's form).
std::vector<std::string> ValidateBvh(std::istream& in, const ImportOptions& options = {});

}  // namespace vid2rig
