// exporters/validator.h — `vid2rig validate`: structural checks of rig files by extension.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace vid2rig {

// One line per defect (empty = clean) for a .bvh, .gltf, .glb, .fbx or joints .json file; an error when the
// file cannot be read or its extension is not one we check.
Expected<std::vector<std::string>> ValidateFile(const std::filesystem::path& path);

}  // namespace vid2rig
