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
  // Bring the file's axes to the contract's Y up. BVH: a Z-up rig (iClone, 3ds Max), guessed from its rest
  // figure, is turned. FBX: the file's declared axes are applied, a left-handed set mirrored; false keeps
  // the file's own axes as they are. glTF is Y up by its spec and ignores it.
  bool fix_up_axis = true;
  // Where relative URIs (a .gltf's external buffers) resolve; ImportFile sets it to the file's folder.
  std::string base_directory;

  bool Check() const { return metres_per_unit >= 0; }
};

}  // namespace vid2rig
