// exporters/joints_json.h — the contract's joints file: per-frame image and world joint positions.
#pragma once

#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "exporters/export_options.h"
#include "skeleton/animation.h"

namespace vid2rig {

// {"format": "vid2rig-joints", "version": 1, fps, width, height, subject_height_m, joints, frames}. For the
// body model the joint names are the contract's ("left_elbow"); other skeletons keep their own names and
// also get "parents". "world" is forward kinematics of the take (metres, Y up). "image" and
// "confidence" come from the take's image track; a take without one (converted mocap) writes
// width = height = 0, no "image", and confidence 1.
Status WriteJointsJson(const Take& take, const ExportOptions& options, std::ostream& out);

// Reads a body-model joints file back into a take: its world positions go through the
// positions-to-rotations solver on a T-pose skeleton with the median bone lengths.
Expected<Take> ReadJointsJson(std::istream& in, const ImportOptions& options);

// Structural check of a joints file, one line per defect (empty = clean). The options are not used (the
// format table's form).
std::vector<std::string> ValidateJointsJson(std::istream& in, const ImportOptions& options = {});

}  // namespace vid2rig
