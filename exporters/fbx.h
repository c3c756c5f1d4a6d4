// exporters/fbx.h — FBX written through Blender's own exporter, read and checked through Assimp.
//
// Debian's Assimp 5.2.5 writes FBX that neither Blender nor Assimp can read back, so we write our GLB
// and let Blender (headless) import it and export FBX (baked animation, no leaf bones), which
// round-trips in Blender and Assimp. Writing needs Blender installed; reading does not.
#pragma once

#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "exporters/export_options.h"
#include "skeleton/animation.h"

namespace vid2rig {

Status WriteFbx(const Take& take, const ExportOptions& options, std::ostream& out);

// The Blender executable WriteFbx would run: options.blender_path, else $VID2RIG_BLENDER, else
// "blender" found on PATH; empty when none is found.
std::string FindBlender(const ExportOptions& options);

// Reads the skin's bones (or, without a skin, the skeleton tree the animation keys most) and the
// first animation of an FBX file (binary or ASCII, as Assimp reads them), resampled at the file's frame
// rate (its TimeMode; from the key spacing when it has none), keys interpolated linearly. Units and axes
// come from the file's own settings (UnitScaleFactor in centimetres, options.metres_per_unit overriding
// it; Up/Front/CoordAxis with their signs, a left-handed set mirrored), turned to metres and Y up (unless
// options.fix_up_axis is off). The rest pose is the skin's bind pose, else the nodes' static transforms.
// Our own FBX reads back to the animation that was written. A name that several nodes share, where a
// bone or channel uses it, is refused.
Expected<Take> ReadFbx(std::istream& in, const ImportOptions& options);

// Structural check of an FBX byte string, one line per defect (empty = clean): Assimp reads it, it has a
// skeleton and an animation, every bone and channel names a node, skin weights are finite and each
// vertex's sum to 1, key times increase, and the take it reads is valid.
std::vector<std::string> ValidateFbx(std::span<const uint8_t> bytes);
// The same for a stream (the format table's form; the options are not used: an FBX embeds what it needs).
std::vector<std::string> ValidateFbx(std::istream& in, const ImportOptions& options);

}  // namespace vid2rig
