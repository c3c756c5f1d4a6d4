// exporters/node_tree_internal.h — what the glTF and FBX readers share: a file's node tree with its rest
// poses and animated properties, the joints chosen from it, the frame rate from its key times, and the
// Take built from them. Private: only exporters/*_reader.cc and node_tree.cc include it; each reader
// turns its own library's scene (tinygltf, Assimp) into these plain types.
//
// For node n, Nworld_n(t) is its world matrix at time t and Nworld_n(rest) the one of the rest pose. Our
// joint j gets world_from_joint W_j(t) = rot(Nworld_j(t))·rot(Nworld_j(rest))⁻¹ and the local rotation
// Q_j = W_p⁻¹·W_j; rest offsets are rest world position differences. The ancestors of the skeleton's root
// (armature rotations, unit scales) are baked in because everything goes through world matrices.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "skeleton/animation.h"
#include "skeleton/status.h"

namespace vid2rig::node_tree {

inline constexpr int kMaxFrames = 1'000'000;
inline constexpr size_t kMaxSamples = 50'000'000;  // frames x nodes evaluated; bounds work on hostile files
inline constexpr double kDefaultFps = 30.0;
inline constexpr size_t kMaxJoints = 32767;  // joint indices are int16
// Where our files keep a joint's End Site, which neither glTF nor FBX has a field for: [x, y, z] in the
// joint node's frame, file units. The glTF writer puts it in the node's extras; Blender keeps it as a bone
// property and writes it into the FBX, where Assimp gives it as node metadata.
inline constexpr std::string_view kEndSiteProperty = "vid2rig_end_site";

// The NTSC rate (24000/1001, 30000/1001, 60000/1001, 120000/1001) within 0.02 % of `fps`, else `fps`.
double SnapNtsc(double fps);

// A file's nodes. children[n] holds only the nodes whose parent is n (a node listed under two parents
// belongs to the first), in file order.
struct NodeTree {
  std::vector<int> parent;  // -1 for a top node
  std::vector<std::vector<int>> children;
  std::vector<std::string> names;  // may be empty or repeated: JointNames makes them unique
  // A limb's tip (BVH's End Site) where the file gives one: a point in the node's own frame at rest, in
  // file units. Empty, or one entry per node.
  std::vector<std::optional<glm::dvec3>> end_sites;
  int Size() const { return static_cast<int>(parent.size()); }
};

// Refuses more than kMaxJoints joints, so that readers can stop before any per-joint work. `format` names
// the file kind in the error ("glTF", "FBX").
Status CheckJointCount(size_t joints, std::string_view format);

// Every node, parents before children (by depth; the depths in linear time, then a sort); an error when the
// parents form a cycle.
Expected<std::vector<int>> ParentsFirst(const NodeTree& tree);

// The `seed` nodes closed under "ancestors up to the common root" of each tree, in depth-first order. More
// than one tree (a forest) gets a synthetic root first, written as -1.
// ParentsFirst's cost, then linear in the nodes; an error when the parents form a cycle.
Expected<std::vector<int>> OrderJoints(const NodeTree& tree, std::span<const int> seed);

// Unique names of the ordered joints: the node's own, "node<N>" when it has none, "Root" for the
// synthetic root, with "_<k>" added to repeats.
std::vector<std::string> JointNames(const NodeTree& tree, std::span<const int> order);

// A node's local transform in its parent's frame, in file units: TRS, or a static matrix that no channel
// animates.
struct LocalPose {
  glm::dvec3 translation{0.0};
  glm::dquat rotation{1, 0, 0, 0};
  glm::dvec3 scale{1.0};
  std::optional<glm::dmat4> matrix;

  glm::dmat4 Matrix() const;
  // The matrix, kept, and its TRS decomposition (which an animated property of the node starts from).
  static LocalPose FromMatrix(const glm::dmat4& m);
};

enum class Path { kTranslation, kRotation, kScale };

// One animated property of one node: key times in seconds, values in the node's local terms and file units
// (translation, scale, or an x, y, z, w rotation).
struct Track {
  int node = -1;
  Path path = Path::kTranslation;
  enum class Interpolation { kLinear, kStep, kCubic } interpolation = Interpolation::kLinear;
  std::vector<float> times;
  std::vector<float> values;  // 3 or 4 (x, y, z, w) components per key
  // kCubic only: each key's in-tangent and then its out-tangent, components each, in value units per
  // second (glTF's CUBICSPLINE layout without the value between them).
  std::vector<float> tangents;

  int Components() const { return path == Path::kRotation ? 4 : 3; }
  glm::dvec4 Value(size_t key) const;
  // The property at time t (clamped to the first and last key): linear (rotations slerped), step, or
  // cubic Hermite between keys (rotations then normalised, as glTF specifies).
  glm::dvec4 Sample(double t) const;
};

// One check for every reader's tracks: refuses key times that are not finite or that decrease, values
// and tangents that are not finite or do not fill the keys, and zero rotations; scales rotations to unit length (a
// file's rotations may carry float error or an exporter's unnormalised values). `where` names the
// channel in the error.
Status CheckTrack(Track& track, std::string_view where);

// Frame rate and frame times from the key times: fps = `declared_fps` when the file states its rate (> 0),
// unless the keys come clearly faster (a 120 Hz capture saved in a 30 fps scene), else 1 / the median key
// interval, rounded to whole frames except the NTSC rates; frames span the first to the last key.
struct Timing {
  double fps = kDefaultFps;
  double start_s = 0;
  int frame_count = 1;
};
Expected<Timing> ChooseTiming(std::span<const Track> tracks, double declared_fps = 0);

// The take of joints `order` (from OrderJoints) over timing.frame_count frames: every node at its
// `rest_local` pose, with the tracks applied per frame; positions scaled by metres_per_unit. The rest pose
// is `bind_local` where given (a skin's bind pose, when the static transforms are some other pose), else
// `rest_local`. `format` names the file kind in errors ("glTF", "FBX").
Expected<Take> BuildTake(const NodeTree& tree, std::span<const int> order, std::span<const LocalPose> rest_local,
                         std::span<const Track> tracks, const Timing& timing, double metres_per_unit,
                         std::string_view format, std::span<const LocalPose> bind_local = {});

}  // namespace vid2rig::node_tree
