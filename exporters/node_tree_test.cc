// The node-tree layer the glTF and FBX readers share, on hand-built trees and tracks with known answers.
#include "exporters/node_tree_internal.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "skeleton/forward_kinematics.h"

namespace vid2rig::node_tree {
namespace {

bool Says(const Status& status, const std::string& text) {
  return !status && status.error().message.find(text) != std::string::npos;
}

Track Rotations(std::vector<float> times, std::vector<float> values) {
  Track track;
  track.node = 0;
  track.path = Path::kRotation;
  track.times = std::move(times);
  track.values = std::move(values);
  return track;
}

TEST(NodeTree, CheckTrackScalesRotationsToUnitLength) {
  Track track = Rotations({0, 1, 1}, {0, 0, 0, 2, 0, 3, 0, 4, 1e-3f, 0, 0, 0});  // equal times are allowed
  ASSERT_TRUE(CheckTrack(track, "channel"));
  EXPECT_FLOAT_EQ(track.values[3], 1.0f);
  EXPECT_FLOAT_EQ(track.values[5], 0.6f);
  EXPECT_FLOAT_EQ(track.values[7], 0.8f);
  EXPECT_FLOAT_EQ(track.values[8], 1.0f);
}

TEST(NodeTree, CheckTrackRefusesWhatNoReaderCanSample) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  Track backwards = Rotations({0, 2, 1}, std::vector<float>(12, 0.5f));
  EXPECT_TRUE(Says(CheckTrack(backwards, "channel 3"), "channel 3: key times not increasing at key 2"));
  Track endless = Rotations({0, inf}, std::vector<float>(8, 0.5f));
  EXPECT_TRUE(Says(CheckTrack(endless, "c"), "key times not increasing at key 1"));
  Track not_a_number = Rotations({0, 1}, {0, 0, 0, 1, 0, nan, 0, 1});
  EXPECT_TRUE(Says(CheckTrack(not_a_number, "c"), "c: non-finite value at key 1"));
  Track zero = Rotations({0, 1}, {0, 0, 0, 1, 0, 0, 0, 0});
  EXPECT_TRUE(Says(CheckTrack(zero, "c"), "c: zero rotation at key 1"));
  Track short_values = Rotations({0, 1}, {0, 0, 0, 1});
  EXPECT_TRUE(Says(CheckTrack(short_values, "c"), "c: 1 values for 2 keys"));
  Track no_keys = Rotations({}, {});  // Sample reads the first key
  EXPECT_TRUE(Says(CheckTrack(no_keys, "c"), "c: no keys"));

  Track translation;
  translation.path = Path::kTranslation;
  translation.times = {0, 1};
  translation.values = {0, 0, 0, 0, 0, 0};  // a zero translation is fine
  EXPECT_TRUE(CheckTrack(translation, "c"));
  translation.values[4] = inf;
  EXPECT_TRUE(Says(CheckTrack(translation, "c"), "non-finite value at key 1"));
}

TEST(NodeTree, JointCountIsRefusedAboveWhatInt16IndicesHold) {
  EXPECT_TRUE(CheckJointCount(kMaxJoints, "glTF"));
  EXPECT_TRUE(Says(CheckJointCount(kMaxJoints + 1, "glTF"), "glTF skeleton has more than 32767 joints"));
}

// 0 → 1 → 2, and 3 alone; 4 → 5.
NodeTree Forest() {
  NodeTree tree;
  tree.parent = {-1, 0, 1, -1, -1, 4};
  tree.children = {{1}, {2}, {}, {}, {5}, {}};
  tree.names = {"hips", "", "hips", "lamp", "other", "hand"};
  return tree;
}

TEST(NodeTree, ParentsComeFirstAndACycleIsRefused) {
  Expected<std::vector<int>> order = ParentsFirst(Forest());
  ASSERT_TRUE(order);
  ASSERT_EQ(order->size(), 6u);
  std::vector<int> position(6);
  for (int i = 0; i < 6; ++i) position[(*order)[i]] = i;
  const NodeTree forest = Forest();
  for (int n = 0; n < 6; ++n) {
    if (forest.parent[n] >= 0) {
      EXPECT_LT(position[forest.parent[n]], position[n]) << n;
    }
  }
  NodeTree cycle;
  cycle.parent = {1, 0};
  cycle.children = {{1}, {0}};
  cycle.names = {"a", "b"};
  EXPECT_FALSE(ParentsFirst(cycle));
}

TEST(NodeTree, JointsOfOneTreeOrOfAForestUnderASyntheticRoot) {
  const NodeTree tree = Forest();
  EXPECT_EQ(*OrderJoints(tree, std::vector<int>{2}), (std::vector<int>{2}));  // one joint is its own root
  const std::vector<int> one_tree = *OrderJoints(tree, std::vector<int>{2, 0});
  EXPECT_EQ(one_tree, (std::vector<int>{0, 1, 2}));  // the node between two joints is one too
  EXPECT_EQ(JointNames(tree, one_tree), (std::vector<std::string>{"hips", "node1", "hips_1"}));

  const std::vector<int> forest = *OrderJoints(tree, std::vector<int>{2, 0, 5, 4});
  EXPECT_EQ(forest, (std::vector<int>{-1, 0, 1, 2, 4, 5}));  // the lamp (3) is in neither tree's joints
  EXPECT_EQ(forest.front(), -1);
  EXPECT_EQ(JointNames(tree, forest).front(), "Root");
  // Depth first: each joint's parent (when a joint) comes before it.
  for (size_t i = 1; i < forest.size(); ++i) {
    const int parent = tree.parent[forest[i]];
    if (parent < 0) continue;
    const auto at = std::find(forest.begin(), forest.end(), parent);
    ASSERT_NE(at, forest.end());
    EXPECT_LT(at - forest.begin(), static_cast<long>(i));
  }
}

TEST(NodeTree, AnUnnamedNodeWhoseDefaultNameIsTakenKeepsItInItsSuffix) {
  NodeTree tree;
  tree.parent = {-1, 0, 1};
  tree.children = {{1}, {2}, {}};
  tree.names = {"node1", "", "node1"};
  EXPECT_EQ(JointNames(tree, std::vector<int>{0, 1, 2}), (std::vector<std::string>{"node1", "node1_1", "node1_2"}));
}

// A chain this deep is a few MB of glTF; walking every node up to the top (the sum of all depths, 5e11 steps
// here) never ends, so neither walk may do that.
TEST(NodeTree, AMillionNodeChainIsOrderedWithoutWalkingEveryDepth) {
  constexpr int kNodes = 1'000'000;
  NodeTree chain;
  chain.parent.resize(kNodes);
  chain.children.resize(kNodes);
  chain.names.resize(kNodes);
  for (int n = 0; n < kNodes; ++n) {
    chain.parent[n] = n - 1;
    if (n + 1 < kNodes) chain.children[n] = {n + 1};
  }
  Expected<std::vector<int>> parents_first = ParentsFirst(chain);
  ASSERT_TRUE(parents_first);
  for (int i = 0; i < kNodes; ++i) ASSERT_EQ((*parents_first)[i], i);
  // Every node a seed, listed leaf first: the common root is still the top.
  std::vector<int> seed(kNodes);
  for (int n = 0; n < kNodes; ++n) seed[n] = kNodes - 1 - n;
  Expected<std::vector<int>> order = OrderJoints(chain, seed);
  ASSERT_TRUE(order);
  ASSERT_EQ(order->size(), static_cast<size_t>(kNodes));
  EXPECT_EQ(order->front(), 0);
  EXPECT_EQ(order->back(), kNodes - 1);
  // Two seeds deep in the chain: the joints start at the upper one.
  order = OrderJoints(chain, std::vector<int>{kNodes - 1, kNodes / 2});
  ASSERT_TRUE(order);
  EXPECT_EQ(order->size(), static_cast<size_t>(kNodes / 2));
  EXPECT_EQ(order->front(), kNodes / 2);
  chain.parent[0] = kNodes - 1;  // closes the chain into a cycle
  EXPECT_FALSE(ParentsFirst(chain));
  EXPECT_FALSE(OrderJoints(chain, std::vector<int>{1}));
}

TEST(NodeTree, StepAndCubicSplineTracksFollowTheirOwnCurves) {
  Track step;
  step.path = Path::kTranslation;
  step.interpolation = Track::Interpolation::kStep;
  step.times = {0, 1};
  step.values = {0, 0, 0, 2, 0, 0};
  ASSERT_TRUE(CheckTrack(step, "step"));
  EXPECT_DOUBLE_EQ(step.Sample(0.9).x, 0.0);
  EXPECT_DOUBLE_EQ(step.Sample(1.0).x, 2.0);

  // x(t) = t^3 over keys at 0, 1 and 3 s: values 0, 1, 27; tangents 3t^2 = 0, 3, 27 (in and out alike). A
  // cubic Hermite segment reproduces a cubic exactly.
  Track cubic;
  cubic.path = Path::kTranslation;
  cubic.interpolation = Track::Interpolation::kCubic;
  cubic.times = {0, 1, 3};
  cubic.values = {0, 0, 0, 1, 0, 0, 27, 0, 0};
  cubic.tangents = {0, 0, 0, 0, 0, 0, 3, 0, 0, 3, 0, 0, 27, 0, 0, 27, 0, 0};
  ASSERT_TRUE(CheckTrack(cubic, "cubic"));
  for (double t : {0.25, 0.5, 1.5, 2.0, 2.75}) EXPECT_NEAR(cubic.Sample(t).x, t * t * t, 1e-5) << t;
  cubic.tangents.pop_back();
  EXPECT_TRUE(Says(CheckTrack(cubic, "cubic"), "cubic: 5 tangents for 3 keys"));

  // A rotation key written at twice unit length: its tangents are scaled with it, as the key is.
  Track doubled = Rotations({0, 1}, {0, 0, 0, 2, 0, 0, 0, 1});
  doubled.interpolation = Track::Interpolation::kCubic;
  doubled.tangents = {0, 0, 0.8f, 0, 0, 0, 0.8f, 0, 0, 0, 0.4f, 0, 0, 0, 0.4f, 0};
  ASSERT_TRUE(CheckTrack(doubled, "doubled"));
  EXPECT_FLOAT_EQ(doubled.values[3], 1.0f);
  EXPECT_FLOAT_EQ(doubled.tangents[2], 0.4f);  // the first key's in- and out-tangent halved
  EXPECT_FLOAT_EQ(doubled.tangents[6], 0.4f);
  EXPECT_FLOAT_EQ(doubled.tangents[10], 0.4f);  // the second key's, already unit, kept

  // A quarter turn about z with zero tangents eases in and out, and is normalised on the way.
  Track turn = Rotations({0, 1}, {0, 0, 0, 1, 0, 0, static_cast<float>(std::sqrt(0.5)), static_cast<float>(std::sqrt(0.5))});
  turn.interpolation = Track::Interpolation::kCubic;
  turn.tangents.assign(16, 0.0f);
  ASSERT_TRUE(CheckTrack(turn, "turn"));
  const glm::dvec4 half = turn.Sample(0.5);
  EXPECT_NEAR(glm::length(half), 1.0, 1e-9);
  EXPECT_NEAR(2 * std::atan2(half.z, half.w), M_PI / 4, 1e-6);  // symmetric: half way at half time
  const glm::dvec4 early = turn.Sample(0.1);
  EXPECT_LT(2 * std::atan2(early.z, early.w), 0.1 * M_PI / 2 * 0.5);  // eased: slower than linear at the start
}

Track EveryKey(double fps, int keys) {
  Track track;
  track.path = Path::kTranslation;
  for (int k = 0; k < keys; ++k) {
    track.times.push_back(static_cast<float>(1.0 + k / fps));  // starts at 1 s
    track.values.insert(track.values.end(), {0, 0, 0});
  }
  return track;
}

TEST(NodeTree, TimingFromTheKeysOrTheDeclaredRate) {
  const std::vector<Track> at_24 = {EveryKey(24, 49)};
  Expected<Timing> timing = ChooseTiming(at_24);
  ASSERT_TRUE(timing);
  EXPECT_DOUBLE_EQ(timing->fps, 24);
  EXPECT_EQ(timing->frame_count, 49);
  EXPECT_NEAR(timing->start_s, 1.0, 1e-6);

  const std::vector<Track> ntsc = {EveryKey(30000.0 / 1001, 31)};
  timing = ChooseTiming(ntsc);
  ASSERT_TRUE(timing);
  EXPECT_DOUBLE_EQ(timing->fps, 30000.0 / 1001);

  // A declared rate holds between sparse keys; keys clearly denser than it are samples of their own.
  const std::vector<Track> sparse = {EveryKey(6, 5)};
  timing = ChooseTiming(sparse, 24);
  ASSERT_TRUE(timing);
  EXPECT_DOUBLE_EQ(timing->fps, 24);
  EXPECT_EQ(timing->frame_count, 17);
  const std::vector<Track> dense = {EveryKey(120, 121)};
  timing = ChooseTiming(dense, 30);
  ASSERT_TRUE(timing);
  EXPECT_DOUBLE_EQ(timing->fps, 120);
  EXPECT_DOUBLE_EQ(SnapNtsc(29.97), 30000.0 / 1001);
  EXPECT_DOUBLE_EQ(SnapNtsc(29.5), 29.5);
}

// A two-bone arm in centimetres under a node that turns the file's axes (a quarter turn about x, as a
// Z-up file's axes node would): the root turns a quarter about the file's z in one second.
TEST(NodeTree, TheTakeHasTheWorldPositionsOfTheFile) {
  NodeTree tree;
  tree.parent = {-1, 0, 1, 2};
  tree.children = {{1}, {2}, {3}, {}};
  tree.names = {"axes", "shoulder", "elbow", "wrist"};
  std::vector<LocalPose> rest(4);
  rest[0].rotation = glm::angleAxis(-M_PI / 2, glm::dvec3(1, 0, 0));  // file z up → our y up
  rest[1].translation = {0, 0, 100};
  rest[2].translation = {30, 0, 0};
  rest[3].translation = {25, 0, 0};
  Track turn = Rotations({0, 1}, {0, 0, 0, 1, 0, 0, static_cast<float>(std::sqrt(0.5)), static_cast<float>(std::sqrt(0.5))});
  turn.node = 1;
  ASSERT_TRUE(CheckTrack(turn, "turn"));
  const std::vector<Track> tracks = {turn};
  const Timing timing{.fps = 4, .start_s = 0, .frame_count = 5};
  const std::vector<int> order = *OrderJoints(tree, std::vector<int>{1, 2, 3});
  Expected<Take> take = BuildTake(tree, order, rest, tracks, timing, 0.01, "test");
  ASSERT_TRUE(take) << take.error().message;
  ASSERT_TRUE(take->Validate());
  ASSERT_EQ(take->animation.frame_count, 5);
  const int joints = take->skeleton.JointCount();
  const std::vector<glm::vec3> positions = AllJointPositions(take->skeleton, take->animation);
  const int wrist = joints - 1;
  // Frame 0: the arm along our x at 1 m up; frame 4: turned a quarter about our y (the file's z), the
  // wrist 0.55 m from the shoulder along our −z (the file's +y is our −z).
  const glm::vec3 wrist_first = positions[wrist];
  const glm::vec3 wrist_last = positions[4 * joints + wrist];
  EXPECT_NEAR(glm::distance(wrist_first, glm::vec3(0.55f, 1.0f, 0.0f)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::distance(wrist_last, glm::vec3(0.0f, 1.0f, -0.55f)), 0.0f, 1e-5f);
  // The file's End Site is kept on the leaf (through the turn into our axes and the unit), and dropped on
  // a joint with children, which BVH cannot carry.
  tree.end_sites.assign(4, std::nullopt);
  tree.end_sites[3] = glm::dvec3(0, 0, -10);  // 10 cm down the file's z: 0.1 m down our y
  tree.end_sites[2] = glm::dvec3(1, 1, 1);
  Expected<Take> with_sites = BuildTake(tree, order, rest, tracks, timing, 0.01, "test");
  ASSERT_TRUE(with_sites) << with_sites.error().message;
  ASSERT_TRUE(with_sites->skeleton.end_sites_m[2]);
  EXPECT_LT(glm::distance(*with_sites->skeleton.end_sites_m[2], glm::vec3(0, -0.1f, 0)), 1e-6f);
  EXPECT_FALSE(with_sites->skeleton.end_sites_m[1]);
  // Frame 2, half way: slerp puts it at 45°.
  const glm::vec3 wrist_half = positions[2 * joints + wrist];
  EXPECT_NEAR(glm::distance(wrist_half, glm::vec3(0.55f * std::sqrt(0.5f), 1.0f, -0.55f * std::sqrt(0.5f))), 0.0f,
              1e-5f);
}

}  // namespace
}  // namespace vid2rig::node_tree
