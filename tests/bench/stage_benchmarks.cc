// tests/bench/stage_benchmarks.cc — Google Benchmark of the per-frame stages: LK tracking of one frame,
// the depth lift (time and peak heap per frame), positions -> rotations, and the BVH and GLB writers.
// Inputs are synthetic (no ../shared): a textured figure for the tracker, a swinging-limb walk for the rest.
//
//   build/tests/bench/vid2rig_benchmarks                  # every benchmark
//   build/tests/bench/vid2rig_benchmarks --benchmark_filter=Lift
//
// Results and how to read them: docs/performance.md.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <sstream>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <opencv2/imgproc.hpp>

#include "converter/lift.h"
#include "converter/tracker.h"
#include "exporters/registry.h"
#include "skeleton/body_model.h"
#include "skeleton/positions_to_rotations.h"

// Heap accounting for the peak-bytes counters: every operator new of this process is counted (OpenCV's
// own allocator is not, which is fine: the lift and the writers use the standard one). The size goes in
// a header before the block, so the unsized delete knows what it frees.
namespace {
std::atomic<long long> g_heap_bytes{0}, g_heap_peak_bytes{0};
constexpr std::size_t kHeader = alignof(std::max_align_t);

void* CountedNew(std::size_t size) {
  void* block = std::malloc(size + kHeader);
  if (block == nullptr) throw std::bad_alloc();
  *static_cast<std::size_t*>(block) = size;
  const long long now = g_heap_bytes.fetch_add(static_cast<long long>(size)) + static_cast<long long>(size);
  long long peak = g_heap_peak_bytes.load();
  while (now > peak && !g_heap_peak_bytes.compare_exchange_weak(peak, now)) {
  }
  return static_cast<char*>(block) + kHeader;
}

void CountedDelete(void* p) noexcept {
  if (p == nullptr) return;
  void* block = static_cast<char*>(p) - kHeader;
  g_heap_bytes.fetch_sub(static_cast<long long>(*static_cast<std::size_t*>(block)));
  std::free(block);
}
}  // namespace

void* operator new(std::size_t size) { return CountedNew(size); }
void* operator new[](std::size_t size) { return CountedNew(size); }
void operator delete(void* p) noexcept { CountedDelete(p); }
void operator delete[](void* p) noexcept { CountedDelete(p); }
void operator delete(void* p, std::size_t) noexcept { CountedDelete(p); }
void operator delete[](void* p, std::size_t) noexcept { CountedDelete(p); }

namespace vid2rig {
namespace {

constexpr double kHeightM = 1.75;
constexpr double kPixelsPerMetre = 200;
constexpr double kFps = 30;

// A walk in place seen from the front: arms and legs swing in the sagittal plane (so their image bones
// foreshorten and their depth signs change twice a stride), the trunk turns a little. World metres, the
// contract's frame (Y up, Z toward the camera), one array per frame.
std::vector<std::array<glm::vec3, body::kJointCount>> SwingingWalk(int frames) {
  const auto rest = body::StandardRestPositions(kHeightM);
  std::vector<std::array<glm::vec3, body::kJointCount>> walk(frames);
  for (int t = 0; t < frames; ++t) {
    const double phase = 2 * M_PI * t / kFps;  // a stride a second
    auto& p = walk[t];
    p = rest;
    const double turn = 0.15 * std::sin(phase);
    for (int j = 1; j < body::kJointCount; ++j) {  // the whole body turns about the vertical through the root
      const glm::vec3 offset = rest[j] - rest[0];
      p[j] = rest[0] + glm::vec3(std::cos(turn) * offset.x + std::sin(turn) * offset.z, offset.y,
                                 -std::sin(turn) * offset.x + std::cos(turn) * offset.z);
    }
    const struct { int root, mid, end; double swing; } limbs[] = {
        {body::kLeftShoulder, body::kLeftElbow, body::kLeftWrist, 0.6 * std::sin(phase)},
        {body::kRightShoulder, body::kRightElbow, body::kRightWrist, -0.6 * std::sin(phase)},
        {body::kLeftHip, body::kLeftKnee, body::kLeftAnkle, -0.5 * std::sin(phase)},
        {body::kRightHip, body::kRightKnee, body::kRightAnkle, 0.5 * std::sin(phase)}};
    for (const auto& limb : limbs) {
      // Arms hang for the swing (the rest pose is a T-pose): both bones straight down from the root.
      const bool arm = limb.root == body::kLeftShoulder || limb.root == body::kRightShoulder;
      const float upper = glm::length(rest[limb.mid] - rest[limb.root]);
      const float lower = glm::length(rest[limb.end] - rest[limb.mid]);
      const glm::vec3 down_forward(0, -static_cast<float>(std::cos(limb.swing)), static_cast<float>(std::sin(limb.swing)));
      const glm::vec3 bend = arm ? down_forward : glm::vec3(0, -1, 0);
      p[limb.mid] = p[limb.root] + upper * down_forward;
      p[limb.end] = p[limb.mid] + lower * glm::normalize(bend + 0.3f * down_forward);
    }
  }
  return walk;
}

// The walk in the image, orthographic: what the tracker would hand the lift.
std::vector<Pose2D> ImageOf(const std::vector<std::array<glm::vec3, body::kJointCount>>& walk) {
  std::vector<Pose2D> poses(walk.size());
  for (size_t t = 0; t < walk.size(); ++t) {
    for (int j = 0; j < body::kJointCount; ++j) {
      poses[t].joint_in_image_px[j] = cv::Point2f(static_cast<float>(320 + kPixelsPerMetre * walk[t][j].x),
                                                  static_cast<float>(440 - kPixelsPerMetre * walk[t][j].y));
      poses[t].confidence[j] = 1;
    }
  }
  return poses;
}

// Depth of a clip of state.range(0) frames: all of LiftSequence (image to metres, the sign solvers).
void BM_LiftSequence(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  const std::vector<Pose2D> poses = ImageOf(SwingingWalk(frames));
  const BodyScale scale = EstimateBodyScale(poses, kHeightM, 0);
  const LiftOptions options;
  long long peak_bytes = 0;
  for (auto _ : state) {
    const long long before = g_heap_bytes.load();
    g_heap_peak_bytes.store(before);
    auto lifted = LiftSequence(poses, kFps, scale, Facing::kFront, options);
    benchmark::DoNotOptimize(lifted);
    peak_bytes = std::max(peak_bytes, g_heap_peak_bytes.load() - before);
  }
  state.SetItemsProcessed(state.iterations() * frames);
  state.counters["peak_heap_bytes_per_frame"] = static_cast<double>(peak_bytes) / frames;
}
BENCHMARK(BM_LiftSequence)->Arg(300)->Arg(3000)->Unit(benchmark::kMillisecond);

// One frame of LK tracking (14 joints, forward-backward, patch checks, silhouette rules) at 640 x 480 on
// a textured figure moving 1 px a frame.
void BM_TrackFrame(benchmark::State& state) {
  cv::Mat noise(540, 700, CV_8U);
  cv::RNG(7).fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(), 2.0);
  const auto frame_at = [&](int x) { return noise(cv::Rect(30 + x, 30, 640, 480)).clone(); };
  const std::vector<Pose2D> poses = ImageOf(SwingingWalk(1));
  cv::Mat mask = cv::Mat::zeros(480, 640, CV_8U);
  const auto& p = poses[0].joint_in_image_px;
  for (int j = 1; j < body::kJointCount; ++j) cv::line(mask, p[body::kParents[j]], p[j], 255, 24);
  cv::circle(mask, p[body::kHead], 24, 255, -1);
  std::array<float, body::kJointCount> bone_max_px{};
  for (int j = 1; j < body::kJointCount; ++j) {
    const cv::Point2f d = p[j] - p[body::kParents[j]];
    bone_max_px[j] = 1.1f * std::hypot(d.x, d.y);
  }
  const cv::Mat frames[2] = {frame_at(0), frame_at(1)};
  JointTracker tracker(TrackerOptions{}, bone_max_px, kPixelsPerMetre * kHeightM);
  tracker.Start(frames[0], poses[0], mask);
  int next = 1;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tracker.Track(frames[next], mask));
    next = 1 - next;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TrackFrame)->Unit(benchmark::kMillisecond);

// A take of the walk: the body-model skeleton and its rotations (what the exporters get).
Take WalkTake(int frames, std::vector<glm::vec3>* joints_in_world_m) {
  for (const auto& pose : SwingingWalk(frames)) joints_in_world_m->insert(joints_in_world_m->end(), pose.begin(), pose.end());
  Take take;
  take.subject_height_m = kHeightM;
  take.skeleton = body::FitSkeleton(*joints_in_world_m, kHeightM);
  PositionsToRotationsJob solve;
  solve.skeleton = &take.skeleton;
  solve.joints_in_world_m = *joints_in_world_m;
  solve.fps = kFps;
  solve.output = &take.animation;
  if (!solve.Run()) std::abort();
  return take;
}

void BM_PositionsToRotations(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  std::vector<glm::vec3> joints_in_world_m;
  Take take = WalkTake(frames, &joints_in_world_m);
  for (auto _ : state) {
    PositionsToRotationsJob solve;
    solve.skeleton = &take.skeleton;
    solve.joints_in_world_m = joints_in_world_m;
    solve.fps = kFps;
    solve.output = &take.animation;
    benchmark::DoNotOptimize(solve.Run());
  }
  state.SetItemsProcessed(state.iterations() * frames);
}
BENCHMARK(BM_PositionsToRotations)->Arg(3000)->Unit(benchmark::kMillisecond);

// A writer of the registry into memory (the file version only adds the temporary file and the rename).
void BM_Write(benchmark::State& state, const char* id) {
  const int frames = static_cast<int>(state.range(0));
  std::vector<glm::vec3> joints_in_world_m;
  const Take take = WalkTake(frames, &joints_in_world_m);
  const ExporterEntry* exporter = FindExporter(id);
  if (exporter == nullptr) std::abort();
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::ostringstream out;
    if (!exporter->write(take, ExportOptions{}, out)) std::abort();
    bytes = out.tellp();
  }
  state.SetItemsProcessed(state.iterations() * frames);
  state.counters["file_bytes_per_frame"] = static_cast<double>(bytes) / frames;
}
BENCHMARK_CAPTURE(BM_Write, bvh, "bvh")->Arg(3000)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, glb, "glb")->Arg(3000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vid2rig

BENCHMARK_MAIN();
