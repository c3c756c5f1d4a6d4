// exporters/gltf.h — glTF 2.0 (.gltf with embedded buffer, .glb) writer, reader and validator.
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

// One node per joint (named as the skeleton), one skin over them with inverseBindMatrices, a skinned
// body mesh (options.body_mesh), and one animation: root translation plus a rotation channel for every
// joint, keyframe times = frame / fps. Each joint's node is oriented so its local +Y points to its
// (first) child in the bind pose, which gives clean bones in Blender; the animation is converted to
// those node frames, so world joint positions are exactly the take's.
Status WriteGlb(const Take& take, const ExportOptions& options, std::ostream& out);
Status WriteGltf(const Take& take, const ExportOptions& options, std::ostream& out);

// Reads the first skin's joints (or, without a skin, the node tree) and the first animation of any
// glTF 2.0 file, resampled at a frame rate guessed from its key times with each sampler's interpolation
// (LINEAR, STEP, CUBICSPLINE). The rest pose is the nodes'
// static TRS; rotations are re-expressed relative to it (identity rest orientation, as our Skeleton).
Expected<Take> ReadGltf(std::istream& in, const ImportOptions& options);

// Structural check of a .gltf or .glb byte string, one line per defect (empty = clean): accessor and
// buffer-view bounds and counts, sampler input/output counts, strictly increasing key times with
// min/max, unit rotation quaternions, normalised skin weights, skin joint uniqueness and
// inverseBindMatrices count; then, on a file clean of those, whatever ReadGltf refuses (a node tree with a
// cycle or a missing child, a non-finite transform, too many joints). A .gltf's external buffers resolve
// in `base_directory` (its folder).
std::vector<std::string> ValidateGltf(std::span<const uint8_t> bytes, const std::string& base_directory = "");
// The same for a stream (the format table's form): options.base_directory is where its buffers resolve.
std::vector<std::string> ValidateGltf(std::istream& in, const ImportOptions& options);

}  // namespace vid2rig
