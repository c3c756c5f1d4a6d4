#include <algorithm>
#include <cmath>
#include <unordered_set>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtx/matrix_decompose.hpp>

#include "exporters/node_tree_internal.h"

namespace vid2rig::node_tree {
namespace {

constexpr double kKeySnap = 1e-3;  // share of a key interval

// Whole frames per second, except the NTSC rates (29.97 = 30000/1001...), which video takes carry and
// which rounding would turn into a drift of a frame every ~33 s.
double RoundFps(double keys_per_second) {
  const double ntsc = SnapNtsc(keys_per_second);
  return ntsc != keys_per_second ? ntsc : std::clamp(std::round(keys_per_second), 1.0, 240.0);
}

// The rotation part of a world matrix (scale and shear removed by Gram-Schmidt). z is x × y, so a mirrored
// matrix still gives a proper rotation.
glm::dquat RotationOf(const glm::dmat4& m) {
  glm::dvec3 x(m[0]), y(m[1]), z;
  if (glm::length(x) < 1e-12 || glm::length(y) < 1e-12) return glm::dquat(1, 0, 0, 0);
  x = glm::normalize(x);
  y = y - glm::dot(y, x) * x;
  if (glm::length(y) < 1e-12) return glm::dquat(1, 0, 0, 0);
  y = glm::normalize(y);
  z = glm::cross(x, y);
  return glm::normalize(glm::quat_cast(glm::dmat3(x, y, z)));
}

// World matrices of every node for one set of local poses.
void WorldMatrices(std::span<const int> parents_first, const NodeTree& tree, std::span<const LocalPose> local,
                   std::vector<glm::dmat4>* world) {
  world->resize(local.size());
  for (int n : parents_first) {
    const glm::dmat4 m = local[n].Matrix();
    (*world)[n] = tree.parent[n] < 0 ? m : (*world)[tree.parent[n]] * m;
  }
}

}  // namespace

double SnapNtsc(double fps) {
  for (double ntsc : {24000.0 / 1001, 30000.0 / 1001, 60000.0 / 1001, 120000.0 / 1001}) {
    if (std::abs(fps - ntsc) < 2e-4 * ntsc) return ntsc;
  }
  return fps;
}

glm::dmat4 LocalPose::Matrix() const {
  if (matrix) return *matrix;
  return glm::translate(glm::dmat4(1.0), translation) * glm::mat4_cast(rotation) * glm::scale(glm::dmat4(1.0), scale);
}

LocalPose LocalPose::FromMatrix(const glm::dmat4& m) {
  LocalPose pose;
  pose.matrix = m;
  glm::dvec3 skew;
  glm::dvec4 perspective;
  if (!glm::decompose(m, pose.scale, pose.rotation, pose.translation, skew, perspective)) {
    pose.scale = glm::dvec3(1.0);
    pose.rotation = glm::dquat(1, 0, 0, 0);
    pose.translation = glm::dvec3(m[3]);
  }
  pose.rotation = glm::normalize(pose.rotation);
  return pose;
}

glm::dvec4 Track::Value(size_t key) const {
  const float* v = &values[key * Components()];
  return path == Path::kRotation ? glm::dvec4(v[0], v[1], v[2], v[3]) : glm::dvec4(v[0], v[1], v[2], 0);
}

glm::dvec4 Track::Sample(double t) const {
  const size_t keys = times.size();
  if (keys == 1 || t <= times.front()) return Value(0);
  if (t >= times.back()) return Value(keys - 1);
  const size_t next = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin());
  const size_t previous = next - 1;
  if (interpolation == Interpolation::kStep || next >= keys) return Value(previous);
  const double span = static_cast<double>(times[next]) - times[previous];
  double a = span > 0 ? std::clamp((t - times[previous]) / span, 0.0, 1.0) : 0.0;
  // Float key times drift from f / fps by ~1e-7 s: a sample that close to a key takes the key itself.
  if (a < kKeySnap) a = 0;
  if (a > 1 - kKeySnap) a = 1;
  const glm::dvec4 v0 = Value(previous), v1 = Value(next);
  if (interpolation == Interpolation::kCubic) {
    // Hermite basis; the tangents are per second, so they scale by the key interval.
    const size_t n = Components();
    glm::dvec4 out_tangent(0), in_tangent(0);
    for (size_t i = 0; i < n; ++i) {
      out_tangent[i] = tangents[(2 * previous + 1) * n + i];
      in_tangent[i] = tangents[2 * next * n + i];
    }
    const double a2 = a * a, a3 = a2 * a;
    glm::dvec4 v = (2 * a3 - 3 * a2 + 1) * v0 + (a3 - 2 * a2 + a) * span * out_tangent + (-2 * a3 + 3 * a2) * v1 +
                   (a3 - a2) * span * in_tangent;
    if (path == Path::kRotation) {
      const double norm = glm::length(v);
      v = norm > 1e-9 ? v / norm : (a < 0.5 ? v0 : v1);
    }
    return v;
  }
  if (path != Path::kRotation) return glm::mix(v0, v1, a);
  const glm::dquat q = glm::slerp(glm::dquat(v0.w, v0.x, v0.y, v0.z), glm::dquat(v1.w, v1.x, v1.y, v1.z), a);
  return {q.x, q.y, q.z, q.w};
}

Status CheckJointCount(size_t joints, std::string_view format) {
  if (joints <= kMaxJoints) return {};
  return MakeError(ErrorKind::kInput, fmt::format("{} skeleton has more than {} joints", format, kMaxJoints));
}

Expected<std::vector<int>> ParentsFirst(const NodeTree& tree) {
  // Each node's depth, memoised: a walk up stops at the first node already known, so a deep chain costs
  // O(nodes), not the sum of its depths (a hostile file of a million nested nodes is a few MB).
  const int nodes = tree.Size();
  constexpr int kUnknown = -1, kOnPath = -2;
  std::vector<int> depth(nodes, kUnknown);
  std::vector<int> path;
  for (int n = 0; n < nodes; ++n) {
    path.clear();
    int a = n;
    while (a >= 0 && depth[a] == kUnknown) {
      depth[a] = kOnPath;
      path.push_back(a);
      a = tree.parent[a];
    }
    if (a >= 0 && depth[a] == kOnPath) return MakeError(ErrorKind::kInput, "the node hierarchy has a cycle");
    int d = a < 0 ? -1 : depth[a];
    for (auto it = path.rbegin(); it != path.rend(); ++it) depth[*it] = ++d;
  }
  std::vector<int> order(nodes);
  for (int n = 0; n < nodes; ++n) order[n] = n;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return depth[a] < depth[b]; });
  return order;
}

Expected<std::vector<int>> OrderJoints(const NodeTree& tree, std::span<const int> seed) {
  Expected<std::vector<int>> parents_first = ParentsFirst(tree);
  if (!parents_first) return std::unexpected(parents_first.error());
  const int nodes = tree.Size();
  // Each node's tree (its top node), and how many seeds lie at or below it, in two linear passes.
  std::vector<int> top(nodes), seeds_below(nodes, 0);
  for (int n : *parents_first) top[n] = tree.parent[n] < 0 ? n : top[tree.parent[n]];
  std::vector<bool> is_seed(nodes, false);
  for (int joint : seed) is_seed[joint] = true;
  for (int n = 0; n < nodes; ++n) seeds_below[n] = is_seed[n] ? 1 : 0;
  for (auto it = parents_first->rbegin(); it != parents_first->rend(); ++it) {
    if (tree.parent[*it] >= 0) seeds_below[tree.parent[*it]] += seeds_below[*it];
  }
  // The trees in the order their first seed comes; each one's common root is the deepest node that has all
  // of its seeds below it: down from the top while one child holds them all and the node is no seed.
  std::vector<int> roots;
  std::vector<bool> tree_seen(nodes, false);
  for (int joint : seed) {
    if (tree_seen[top[joint]]) continue;
    tree_seen[top[joint]] = true;
    int root = top[joint];
    const int all = seeds_below[root];
    for (bool descended = true; descended && !is_seed[root];) {
      descended = false;
      for (int c : tree.children[root]) {
        if (seeds_below[c] == all) {
          root = c, descended = true;
          break;
        }
      }
    }
    roots.push_back(root);
  }
  // Depth first from each common root through the nodes on the way to a seed.
  std::vector<int> order;
  if (roots.size() > 1) order.push_back(-1);
  for (int root : roots) {
    std::vector<int> stack = {root};
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      order.push_back(n);
      const std::vector<int>& children = tree.children[n];
      for (auto c = children.rbegin(); c != children.rend(); ++c) {
        if (seeds_below[*c] > 0) stack.push_back(*c);
      }
    }
  }
  return order;
}

std::vector<std::string> JointNames(const NodeTree& tree, std::span<const int> order) {
  std::vector<std::string> names;
  std::unordered_set<std::string> used;
  for (int n : order) {
    const std::string base = n < 0 ? "Root" : (tree.names[n].empty() ? fmt::format("node{}", n) : tree.names[n]);
    std::string name = base;
    for (int k = 1; !used.insert(name).second; ++k) name = fmt::format("{}_{}", base, k);
    names.push_back(name);
  }
  return names;
}

Status CheckTrack(Track& track, std::string_view where) {
  const size_t components = track.Components();
  if (track.times.empty()) return MakeError(ErrorKind::kInput, fmt::format("{}: no keys", where));
  const bool cubic = track.interpolation == Track::Interpolation::kCubic;
  if (cubic && track.tangents.size() != 2 * track.values.size()) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: {} tangents for {} keys", where,
                                                    track.tangents.size() / components, track.times.size()));
  }
  if (track.values.size() != track.times.size() * components) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: {} values for {} keys", where,
                                                    track.values.size() / components, track.times.size()));
  }
  for (size_t k = 0; k < track.times.size(); ++k) {
    if (!std::isfinite(track.times[k]) || (k > 0 && track.times[k] < track.times[k - 1])) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: key times not increasing at key {}", where, k));
    }
    float* v = &track.values[k * components];
    double norm2 = 0;
    for (size_t i = 0; i < components; ++i) {
      if (!std::isfinite(v[i])) return MakeError(ErrorKind::kInput, fmt::format("{}: non-finite value at key {}", where, k));
      norm2 += static_cast<double>(v[i]) * v[i];
    }
    if (track.path != Path::kRotation) continue;
    const double norm = std::sqrt(norm2);
    if (!std::isfinite(norm) || norm < 1e-6) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: zero rotation at key {}", where, k));
    }
    for (size_t i = 0; i < components; ++i) v[i] = static_cast<float>(v[i] / norm);
    // The key's tangents scale with it: the curve keeps its shape through the unit key (exactly where the
    // neighbouring keys share a length; a file's rotation keys are near unit anyway).
    if (cubic) {
      for (size_t i = 0; i < 2 * components; ++i) {
        float& tangent = track.tangents[2 * k * components + i];
        tangent = static_cast<float>(tangent / norm);
      }
    }
  }
  if (!cubic) return {};
  for (size_t i = 0; i < track.tangents.size(); ++i) {
    if (!std::isfinite(track.tangents[i])) {
      return MakeError(ErrorKind::kInput, fmt::format("{}: non-finite tangent at key {}", where, i / (2 * components)));
    }
  }
  return {};
}

Expected<Timing> ChooseTiming(std::span<const Track> tracks, double declared_fps) {
  Timing timing;
  std::vector<double> intervals;
  double start = INFINITY, end = -INFINITY;
  for (const Track& track : tracks) {
    if (track.times.empty()) continue;
    start = std::min<double>(start, track.times.front());
    end = std::max<double>(end, track.times.back());
    for (size_t k = 1; k < track.times.size(); ++k) {
      const double dt = static_cast<double>(track.times[k]) - track.times[k - 1];
      if (dt > 1e-6) intervals.push_back(dt);
    }
  }
  if (declared_fps > 0) timing.fps = declared_fps;
  if (!std::isfinite(start)) return timing;
  timing.start_s = start;
  if (!intervals.empty()) {
    const auto middle = intervals.begin() + intervals.size() / 2;
    std::nth_element(intervals.begin(), middle, intervals.end());
    // Keys at least a third of a frame closer than the declared rate are samples of their own rate.
    if (declared_fps <= 0 || *middle < 0.75 / declared_fps) timing.fps = RoundFps(1.0 / *middle);
  }
  const double frames = std::floor((end - start) * timing.fps + 0.5) + 1;
  if (!(frames <= kMaxFrames)) {
    return MakeError(ErrorKind::kInput, fmt::format("animation too long ({} s at {} fps)", end - start, timing.fps));
  }
  timing.frame_count = static_cast<int>(frames);
  return timing;
}

Expected<Take> BuildTake(const NodeTree& tree, std::span<const int> order, std::span<const LocalPose> rest_local,
                         std::span<const Track> tracks, const Timing& timing, double metres_per_unit,
                         std::string_view format, std::span<const LocalPose> bind_local) {
  Expected<std::vector<int>> parents_first = ParentsFirst(tree);
  if (!parents_first) return std::unexpected(parents_first.error());
  const int joints = static_cast<int>(order.size());
  if (Status count = CheckJointCount(order.size(), format); !count) return std::unexpected(count.error());
  const int frames = timing.frame_count;
  if (static_cast<size_t>(frames) * tree.Size() > kMaxSamples) {
    return MakeError(ErrorKind::kInput, fmt::format("animation too large ({} frames x {} nodes)", frames, tree.Size()));
  }
  Take take;
  Skeleton& skeleton = take.skeleton;
  skeleton.names = JointNames(tree, order);
  std::vector<int> joint_of_node(tree.Size(), -1);
  for (int j = 0; j < joints; ++j) {
    if (order[j] >= 0) joint_of_node[order[j]] = j;
  }
  for (int j = 0; j < joints; ++j) {
    const int n = order[j];
    int parent = -1;
    if (j > 0) parent = n >= 0 && tree.parent[n] >= 0 ? joint_of_node[tree.parent[n]] : -1;
    if (j > 0 && parent < 0) parent = 0;  // a tree's top under the synthetic root
    skeleton.parents.push_back(static_cast<int16_t>(parent));
  }

  // World pose of every joint (position and orientation) at rest and per frame; the synthetic root stays
  // at the origin.
  std::vector<LocalPose> local(rest_local.begin(), rest_local.end());
  std::vector<glm::dmat4> world;
  std::vector<glm::dvec3> position_m;
  std::vector<glm::dquat> orientation;
  // frame -1 is the rest pose.
  const std::span<const LocalPose> rest_pose = bind_local.empty() ? rest_local : bind_local;
  auto joint_poses = [&](int frame) {
    if (frame < 0) {
      local.assign(rest_pose.begin(), rest_pose.end());
    } else {
      local.assign(rest_local.begin(), rest_local.end());
    }
    const double t = timing.start_s + frame / timing.fps;
    for (const Track& track : frame < 0 ? std::span<const Track>() : tracks) {
      LocalPose& pose = local[track.node];
      pose.matrix.reset();  // an animated node is TRS (decomposed when the file gave a matrix)
      const glm::dvec4 v = track.Sample(t);
      switch (track.path) {
        case Path::kTranslation: pose.translation = glm::dvec3(v); break;
        case Path::kRotation: pose.rotation = glm::normalize(glm::dquat(v.w, v.x, v.y, v.z)); break;
        case Path::kScale: pose.scale = glm::dvec3(v); break;
      }
    }
    WorldMatrices(*parents_first, tree, local, &world);
    position_m.assign(joints, glm::dvec3(0.0));
    orientation.assign(joints, glm::dquat(1, 0, 0, 0));
    for (int j = 0; j < joints; ++j) {
      if (order[j] < 0) continue;
      position_m[j] = metres_per_unit * glm::dvec3(world[order[j]][3]);
      orientation[j] = RotationOf(world[order[j]]);
    }
  };
  joint_poses(-1);
  const std::vector<glm::dvec3> rest_position_m = position_m;
  const std::vector<glm::dquat> rest_orientation = orientation;
  std::vector<bool> leaf(joints, true);  // an End Site tips a limb: leaves only, as in BVH
  for (int j = 1; j < joints; ++j) leaf[skeleton.parents[j]] = false;
  for (int j = 0; j < joints; ++j) {
    const int p = skeleton.parents[j];
    skeleton.rest_offsets_m.push_back(glm::vec3(p < 0 ? rest_position_m[j] : rest_position_m[j] - rest_position_m[p]));
    // The tip through the node's rest world matrix, as an offset from the joint (whose rest frame is the
    // world's axes): so a file's armature scale and axes apply to it as to the joints.
    std::optional<glm::vec3> end_site;
    const int n = order[j];
    if (leaf[j] && n >= 0 && static_cast<size_t>(n) < tree.end_sites.size() && tree.end_sites[n]) {
      const glm::dvec3 tip_m = metres_per_unit * glm::dvec3(world[n] * glm::dvec4(*tree.end_sites[n], 1.0));
      if (const glm::dvec3 offset_m = tip_m - rest_position_m[j]; std::isfinite(glm::length(offset_m))) {
        end_site = glm::vec3(offset_m);
      }
    }
    skeleton.end_sites_m.push_back(end_site);
  }

  Animation& animation = take.animation;
  animation.fps = timing.fps;
  animation.frame_count = frames;
  animation.root_translations_m.resize(frames);
  animation.local_rotations.resize(static_cast<size_t>(frames) * joints);
  // Joint origins in the parent's (animated, world-aligned-at-rest) frame; kept only where they move.
  std::vector<glm::vec3> local_translations_m(static_cast<size_t>(frames) * joints);
  bool translations_move = false;
  const double tolerance_m = 1e-5;
  std::vector<glm::dquat> world_from_joint(joints);
  for (int f = 0; f < frames; ++f) {
    joint_poses(f);
    const size_t base = static_cast<size_t>(f) * joints;
    for (int j = 0; j < joints; ++j) {
      world_from_joint[j] = glm::normalize(orientation[j] * glm::inverse(rest_orientation[j]));
      const int p = skeleton.parents[j];
      glm::dquat q = p < 0 ? world_from_joint[j] : glm::normalize(glm::inverse(world_from_joint[p]) * world_from_joint[j]);
      if (f > 0 && glm::dot(glm::dquat(animation.local_rotations[base - joints + j]), q) < 0) q = -q;
      animation.local_rotations[base + j] = glm::normalize(glm::quat(q));
      if (p < 0) {
        animation.root_translations_m[f] = glm::vec3(position_m[j]);
        local_translations_m[base + j] = skeleton.rest_offsets_m[j];
        continue;
      }
      const glm::dvec3 offset_m = glm::inverse(world_from_joint[p]) * (position_m[j] - position_m[p]);
      local_translations_m[base + j] = glm::vec3(offset_m);
      if (glm::length(offset_m - glm::dvec3(skeleton.rest_offsets_m[j])) > tolerance_m) translations_move = true;
    }
  }
  if (translations_move) animation.local_translations_m = std::move(local_translations_m);

  // A take a reader accepts must be one every writer can write.
  if (auto valid = take.Validate(); !valid) {
    return MakeError(ErrorKind::kInput, fmt::format("{} gives an invalid take: {}", format, valid.error().message));
  }
  return take;
}

}  // namespace vid2rig::node_tree
