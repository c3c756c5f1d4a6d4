// converter/convert_command.h — `vid2rig convert`: any supported input to every requested output.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace vid2rig {

struct ConvertOptions {
  std::string input;                 // .bvh/.gltf/.glb/.json mocap, or a video / image sequence / camera:N
  std::vector<std::string> outputs;  // one file per -o; the format comes from each extension
  std::string joints_path;           // --joints: also write the joints file here
  double subject_height_m = 1.75;    // metric scale for video; recorded in the joints file
  double fps = 0;                    // > 0 overrides the input's frame rate (0.01-1000 when given)
  double metres_per_unit = 0;        // mocap input: metres per file unit; 0: BVH guesses, glTF 1, FBX its own (> 0 when given)
  bool fix_up_axis = true;           // BVH input: turn Z-up rigs to Y up
  bool body_mesh = true;             // glTF/FBX: include the skinned body mesh
  bool to_body_model = false;        // mocap input: map onto the 16-joint body model by joint names
  std::string blender_path;          // FBX: Blender executable (default: $VID2RIG_BLENDER or PATH)
  std::string facing = "auto";       // video: front | back | auto
  std::string background_path;       // video: clean background plate
  std::string smoothing = "butterworth";  // video: butterworth | oneeuro | none
  // Video, butterworth: the zero-lag filter's -3 dB cutoff, Hz, 0.1-400 (unset: SmoothingOptions' 6 Hz).
  // Faster motion keeps more of itself with a higher one, at the price of more tracking jitter.
  std::optional<double> smooth_cutoff_hz;
  int64_t max_frames = 1'000'000;    // video: refuse to read more frames than this
  int max_dimension_px = 8192;       // video: refuse frames wider or taller than this
  bool live = false;                 // video: read the input once, as a stream (camera:N always is)
  // The options the user typed ("--background", ...), so that Check() can refuse one the input's kind
  // would silently ignore (a plate given with a BVH input) and an explicit --fps 0 or --input-scale 0.
  std::vector<std::string> given;

  Status Check() const;
};

// Reads the input once and writes every output (each atomically). Errors carry their ErrorKind.
Status RunConvert(const ConvertOptions& options);

}  // namespace vid2rig
