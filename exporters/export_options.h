// exporters/export_options.h — options shared by every writer and reader.
#pragma once

#include <string>

namespace vid2rig {

struct ExportOptions {
  // glTF/GLB/FBX: add a simple skinned body (a box per bone, rigid weights) so the figure shows in
  // any viewer. Without it the file holds the joints and their skin (the armature an importer builds),
  // and no mesh.
  bool body_mesh = true;
  // FBX: the Blender executable to run; empty means $VID2RIG_BLENDER, else "blender" on PATH.
  std::string blender_path;
  // BVH: decimals written for channel values (OFFSETs use 6).
  int bvh_decimals = 6;

  bool Check() const { return bvh_decimals >= 1 && bvh_decimals <= 9; }
};

struct ImportOptions {
  // Metres per file unit; 0: the format's own (glTF metres, FBX its UnitScaleFactor) or, for BVH, a guess
  // from the rest pose's height (see docs/formats.md, "Reading foreign files").
  double metres_per_unit = 0;
  // Turn Z-up rigs (iClone, 3ds Max) to the contract's Y up.
  bool fix_up_axis = true;
  // Where relative URIs (a .gltf's external buffers) resolve; ImportFile sets it to the file's folder.
  std::string base_directory;

  bool Check() const { return metres_per_unit >= 0; }
};

}  // namespace vid2rig
