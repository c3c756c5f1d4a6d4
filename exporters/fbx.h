// exporters/fbx.h — FBX through Blender's own exporter.
//
// Debian's Assimp 5.2.5 writes FBX that neither Blender nor Assimp can read back, so we write our GLB
// and let Blender (headless) import it and export FBX (baked animation, no leaf bones), which
// round-trips in Blender and Assimp. Needs Blender installed.
#pragma once

#include <ostream>
#include <string>

#include "exporters/export_options.h"
#include "skeleton/animation.h"

namespace vid2rig {

Status WriteFbx(const Take& take, const ExportOptions& options, std::ostream& out);

// The Blender executable WriteFbx would run: options.blender_path, else $VID2RIG_BLENDER, else
// "blender" found on PATH; empty when none is found.
std::string FindBlender(const ExportOptions& options);

}  // namespace vid2rig
