// exporters/gltf_test.cc — glTF/GLB writer and reader round trips, file structure read back with tinygltf,
// bind pose, Assimp import, the structural validator on clean and broken files, the shared third-party
// rigs, and hostile input.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "exporters/bvh.h"
#include "exporters/gltf.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

namespace fs = std::filesystem;

Animation SmoothRandomAnimation(const Skeleton& skeleton, int frame_count, unsigned seed) {
  return testing::TumblingAnimation(skeleton, frame_count, seed, 120);
}

Take BodyTake(int frame_count = 30) {
  Take take;
  take.skeleton = body::StandardSkeleton(1.75);
  take.animation = SmoothRandomAnimation(take.skeleton, frame_count, 11);
  take.subject_height_m = 1.75;
  return take;
}

// A CMU-like 31-joint tree: spine of 5, neck/head, two arms of 6 with a finger and thumb, two legs of
// 5; bones in assorted directions, some zero-length, like real mocap.
Skeleton GenericSkeleton() {
  Skeleton s;
  auto add = [&](const std::string& name, int parent, glm::vec3 offset, bool end_site = false) {
    s.names.push_back(name);
    s.parents.push_back(static_cast<int16_t>(parent));
    s.rest_offsets_m.push_back(offset);
    s.end_sites_m.push_back(end_site ? std::optional<glm::vec3>(0.5f * offset + glm::vec3(0, 0.01f, 0)) : std::nullopt);
    return s.JointCount() - 1;
  };
  const int hips = add("Hips", -1, {0, 0.95f, 0});
  for (int side = 0; side < 2; ++side) {
    const float x = side == 0 ? 1.0f : -1.0f;
    const std::string prefix = side == 0 ? "Left" : "Right";
    int j = add(prefix + "HipJoint", hips, {0, 0, 0});
    j = add(prefix + "UpLeg", j, {0.09f * x, -0.08f, 0.02f});
    j = add(prefix + "Leg", j, {0.01f * x, -0.42f, 0.01f});
    j = add(prefix + "Foot", j, {0, -0.41f, -0.03f});
    add(prefix + "ToeBase", j, {0, -0.04f, 0.13f}, true);
  }
  int spine = add("LowerBack", hips, {0, 0.02f, 0});
  spine = add("Spine", spine, {0, 0.12f, 0.01f});
  spine = add("Spine1", spine, {0, 0.13f, -0.01f});
  int neck = add("Neck", spine, {0, 0.1f, 0});
  neck = add("Neck1", neck, {0, 0.06f, 0.01f});
  add("Head", neck, {0, 0.08f, 0}, true);
  for (int side = 0; side < 2; ++side) {
    const float x = side == 0 ? 1.0f : -1.0f;
    const std::string prefix = side == 0 ? "Left" : "Right";
    int j = add(prefix + "Shoulder", spine, {0.03f * x, 0.08f, 0});
    j = add(prefix + "Arm", j, {0.15f * x, 0.01f, 0});
    j = add(prefix + "ForeArm", j, {0.28f * x, -0.01f, 0});
    const int hand = add(prefix + "Hand", j, {0.25f * x, 0, 0});
    j = add(prefix + "HandThumb", hand, {0.02f * x, -0.01f, 0.03f});
    add(prefix + "ThumbEnd", j, {0.03f * x, 0, 0.02f});
    j = add(prefix + "Fingers", hand, {0.08f * x, 0, 0});
    add(prefix + "FingerEnd", j, {0.04f * x, 0, 0}, true);
  }
  EXPECT_TRUE(s.Validate()) << s.Validate().error().message;
  return s;
}

Take GenericTake(int frame_count = 40) {
  Take take;
  take.skeleton = GenericSkeleton();
  take.animation = SmoothRandomAnimation(take.skeleton, frame_count, 5);
  return take;
}

// A Bandai-style take: every joint's translation is animated too.
Take TranslatingTake() {
  Take take = BodyTake(20);
  const int joints = take.skeleton.JointCount();
  for (int f = 0; f < take.animation.frame_count; ++f) {
    for (int j = 0; j < joints; ++j) {
      const float stretch = j % 3 == 0 ? 1.0f : 1.0f + 0.2f * std::sin(0.3f * f + j);
      take.animation.local_translations_m.push_back(stretch * take.skeleton.rest_offsets_m[j]);
    }
  }
  return take;
}

std::string Written(const Take& take, bool binary, const ExportOptions& options = {}) {
  std::ostringstream out;
  const Status status = binary ? WriteGlb(take, options, out) : WriteGltf(take, options, out);
  EXPECT_TRUE(status.has_value()) << status.error().message;
  return out.str();
}

std::span<const uint8_t> Bytes(const std::string& s) { return {reinterpret_cast<const uint8_t*>(s.data()), s.size()}; }

Expected<Take> ReadBack(const std::string& bytes, const ImportOptions& options = {}) {
  std::istringstream in(bytes);
  return ReadGltf(in, options);
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

const fs::path kRigs = fs::path(VID2RIG_SHARED_DIR) / "data" / "rigs";
const fs::path kMocap = fs::path(VID2RIG_SHARED_DIR) / "data" / "mocap";

bool ImageBytes(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
  return true;
}

tinygltf::Model ParseModel(const std::string& bytes) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&ImageBytes, nullptr);
  std::string error, warning;
  const bool ok = bytes.starts_with("glTF")
                      ? loader.LoadBinaryFromMemory(&model, &error, &warning, Bytes(bytes).data(), bytes.size())
                      : loader.LoadASCIIFromString(&model, &error, &warning, bytes.data(), bytes.size(), "");
  EXPECT_TRUE(ok) << error;
  return model;
}

std::string SerializeGlb(const tinygltf::Model& model) {
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  EXPECT_TRUE(writer.WriteGltfSceneToStream(&model, out, false, true));
  return out.str();
}

void ExpectSamePositions(const Take& a, const Take& b, double tolerance_m) {
  ASSERT_EQ(a.skeleton.names, b.skeleton.names);
  ASSERT_EQ(a.skeleton.parents, b.skeleton.parents);
  ASSERT_EQ(a.animation.frame_count, b.animation.frame_count);
  EXPECT_DOUBLE_EQ(a.animation.fps, b.animation.fps);
  const std::vector<glm::vec3> pa = AllJointPositions(a.skeleton, a.animation);
  const std::vector<glm::vec3> pb = AllJointPositions(b.skeleton, b.animation);
  ASSERT_EQ(pa.size(), pb.size());
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) worst = std::max<double>(worst, glm::length(pa[i] - pb[i]));
  EXPECT_LT(worst, tolerance_m);
  const std::vector<glm::vec3> ra = RestJointPositions(a.skeleton), rb = RestJointPositions(b.skeleton);
  for (size_t j = 0; j < ra.size(); ++j) EXPECT_LT(glm::length(ra[j] - rb[j]), 1e-5) << a.skeleton.names[j];
}

// Keeps what the tests wrote for the Khronos validator: VID2RIG_KEEP_GLB=1 writes under TempDir().
void Keep(const std::string& name, const std::string& bytes) {
  if (!std::getenv("VID2RIG_KEEP_GLB")) return;
  const fs::path path = fs::path(::testing::TempDir()) / name;
  std::ofstream(path, std::ios::binary) << bytes;
  std::printf("kept %s\n", path.string().c_str());
}

// --- 1. Round trips -----------------------------------------------------------------------------------

TEST(Gltf, GlbRoundTripKeepsEveryJointPosition) {
  const Take take = BodyTake(30);
  const std::string glb = Written(take, true);
  Keep("vid2rig_body.glb", glb);
  ASSERT_TRUE(glb.starts_with("glTF"));
  Expected<Take> back = ReadBack(glb);
  ASSERT_TRUE(back) << back.error().message;
  ExpectSamePositions(take, *back, 1e-4);
  EXPECT_TRUE(back->animation.local_translations_m.empty());
}

TEST(Gltf, GltfTextRoundTripKeepsEveryJointPosition) {
  const Take take = BodyTake(30);
  const std::string gltf = Written(take, false);
  Keep("vid2rig_body.gltf", gltf);
  ASSERT_EQ(gltf.front(), '{');
  EXPECT_NE(gltf.find("data:application/octet-stream;base64,"), std::string::npos);
  EXPECT_NE(gltf.find("\"generator\": \"vid2rig\""), std::string::npos);
  Expected<Take> back = ReadBack(gltf);
  ASSERT_TRUE(back) << back.error().message;
  ExpectSamePositions(take, *back, 1e-4);
}

TEST(Gltf, RoundTripOfAGenericSkeletonWithZeroLengthBones) {
  const Take take = GenericTake();
  const std::string glb = Written(take, true);
  Keep("vid2rig_generic31.glb", glb);
  Expected<Take> back = ReadBack(glb);
  ASSERT_TRUE(back) << back.error().message;
  ExpectSamePositions(take, *back, 1e-4);
}

TEST(Gltf, EndSitesSurviveInTheNodesExtras) {
  // glTF has no End Site; ours ride in the leaf nodes' extras, so BVH -> glTF -> BVH keeps the head top
  // and the toes, in length and direction (the BVH writer's fallback is a quarter of the incoming bone).
  Take take;
  take.skeleton = GenericSkeleton();
  take.animation = SmoothRandomAnimation(take.skeleton, 5, 3);
  int with_end_sites = 0;
  for (const auto& e : take.skeleton.end_sites_m) with_end_sites += e.has_value();
  ASSERT_GE(with_end_sites, 3);
  for (bool binary : {true, false}) {
    Expected<Take> back = ReadBack(Written(take, binary));
    ASSERT_TRUE(back) << back.error().message;
    ASSERT_EQ(back->skeleton.end_sites_m.size(), take.skeleton.end_sites_m.size());
    for (size_t j = 0; j < take.skeleton.end_sites_m.size(); ++j) {
      ASSERT_EQ(back->skeleton.end_sites_m[j].has_value(), take.skeleton.end_sites_m[j].has_value()) << j;
      if (take.skeleton.end_sites_m[j]) {
        EXPECT_LT(glm::length(*back->skeleton.end_sites_m[j] - *take.skeleton.end_sites_m[j]), 1e-6f) << j;
      }
    }
  }
}

TEST(Gltf, RoundTripOfAnimatedTranslations) {
  const Take take = TranslatingTake();
  const std::string glb = Written(take, true);
  Keep("vid2rig_translating.glb", glb);
  Expected<Take> back = ReadBack(glb);
  ASSERT_TRUE(back) << back.error().message;
  ExpectSamePositions(take, *back, 1e-4);
  EXPECT_FALSE(back->animation.local_translations_m.empty());
}

TEST(Gltf, RoundTripWithoutBodyMeshAndOfOneFrame) {
  ExportOptions no_mesh;
  no_mesh.body_mesh = false;
  const Take take = BodyTake(30);
  const std::string glb = Written(take, true, no_mesh);
  Keep("vid2rig_nomesh.glb", glb);
  const tinygltf::Model model = ParseModel(glb);
  // No mesh, but the skin stays: importers build their armature from it (Blender makes empties without).
  EXPECT_TRUE(model.meshes.empty());
  ASSERT_EQ(model.skins.size(), 1u);
  EXPECT_EQ(model.skins[0].joints.size(), static_cast<size_t>(take.skeleton.JointCount()));
  EXPECT_EQ(model.nodes.size(), static_cast<size_t>(take.skeleton.JointCount()));
  EXPECT_EQ(model.scenes[0].nodes, std::vector<int>{0});
  Expected<Take> back = ReadBack(glb);
  ASSERT_TRUE(back) << back.error().message;
  ExpectSamePositions(take, *back, 1e-4);

  const Take still = BodyTake(1);
  const std::string one = Written(still, true);
  Keep("vid2rig_oneframe.glb", one);
  Expected<Take> back_one = ReadBack(one);
  ASSERT_TRUE(back_one) << back_one.error().message;
  EXPECT_EQ(back_one->animation.fps, 30);  // one key: the default rate
  ExpectSamePositions(still, *back_one, 1e-4);
}

TEST(Gltf, RoundTripAtAnNtscRate) {
  Take take = BodyTake(100);
  take.animation.fps = 30000.0 / 1001;
  Expected<Take> back = ReadBack(Written(take, true));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_NEAR(back->animation.fps, take.animation.fps, 1e-9);
  back->animation.fps = take.animation.fps;
  ExpectSamePositions(take, *back, 1e-4);
}

TEST(Gltf, ACubicSplineSamplerIsReadAlongItsCurve) {
  // Our GLB at 30 fps with the root's translation replaced by one CUBICSPLINE segment over its second:
  // y(t) = 1 + t^3, so keys y = 1 and 2, out-tangent 0 at the first and in-tangent 3 at the second. The
  // first key's in-tangent and the last's out-tangent lie outside the segment: junk, which must not count.
  tinygltf::Model model = ParseModel(Written(BodyTake(31), true));
  tinygltf::Animation& animation = model.animations[0];
  const auto channel = std::find_if(animation.channels.begin(), animation.channels.end(),
                                    [](const tinygltf::AnimationChannel& c) { return c.target_path == "translation"; });
  ASSERT_NE(channel, animation.channels.end());
  const std::vector<float> times = {0, 1};
  const std::vector<float> keys = {0, 1000, 0, 0, 1, 0, 0, 0, 0,     // in-tangent (junk), value, out-tangent
                                   0, 3, 0, 0, 2, 0, 0, -1000, 0};  // in-tangent, value, out-tangent (junk)
  tinygltf::Buffer buffer;
  buffer.data.resize(4 * (times.size() + keys.size()));
  std::memcpy(buffer.data.data(), times.data(), 4 * times.size());
  std::memcpy(buffer.data.data() + 4 * times.size(), keys.data(), 4 * keys.size());
  model.buffers.push_back(buffer);
  const int buffer_index = static_cast<int>(model.buffers.size()) - 1;
  const auto add_accessor = [&](size_t offset_floats, size_t count, int type, std::vector<double> min,
                                std::vector<double> max) {
    tinygltf::BufferView view;
    view.buffer = buffer_index;
    view.byteOffset = 4 * offset_floats;
    view.byteLength = 4 * count * (type == TINYGLTF_TYPE_SCALAR ? 1 : 3);
    model.bufferViews.push_back(view);
    tinygltf::Accessor accessor;
    accessor.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    accessor.count = count;
    accessor.type = type;
    accessor.minValues = std::move(min);
    accessor.maxValues = std::move(max);
    model.accessors.push_back(accessor);
    return static_cast<int>(model.accessors.size()) - 1;
  };
  tinygltf::AnimationSampler& sampler = animation.samplers[channel->sampler];
  sampler.input = add_accessor(0, 2, TINYGLTF_TYPE_SCALAR, {0}, {1});
  sampler.output = add_accessor(2, 6, TINYGLTF_TYPE_VEC3, {}, {});
  sampler.interpolation = "CUBICSPLINE";
  const int root_node = channel->target_node;
  ASSERT_TRUE(model.nodes[root_node].rotation.empty() || model.nodes[root_node].rotation[3] == 1.0);

  Expected<Take> back = ReadBack(SerializeGlb(model));
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->animation.frame_count, 31);
  ASSERT_EQ(back->skeleton.parents[0], -1);
  for (int f = 0; f <= 30; f += 5) {
    const double t = f / 30.0;
    EXPECT_NEAR(back->animation.root_translations_m[f].y, 1 + t * t * t, 1e-4) << f;
  }
}

TEST(Gltf, MoreThan255JointsUseUnsignedShortJoints) {
  Take take;
  Skeleton& s = take.skeleton;
  for (int j = 0; j < 300; ++j) {
    s.names.push_back(fmt::format("J{}", j));
    s.parents.push_back(static_cast<int16_t>(j == 0 ? -1 : j < 150 ? j - 1 : (j == 150 ? 0 : j - 1)));
    s.rest_offsets_m.push_back(j == 0 ? glm::vec3(0, 1, 0) : glm::vec3(j < 150 ? 0.01f : -0.01f, 0.002f, 0));
    s.end_sites_m.push_back(std::nullopt);
  }
  take.animation = SmoothRandomAnimation(s, 5, 2);
  const std::string glb = Written(take, true);
  Keep("vid2rig_300joints.glb", glb);
  const tinygltf::Model model = ParseModel(glb);
  const auto& attributes = model.meshes.at(0).primitives.at(0).attributes;
  EXPECT_EQ(model.accessors[attributes.at("JOINTS_0")].componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
  const std::vector<std::string> defects = ValidateGltf(Bytes(glb));
  EXPECT_TRUE(defects.empty()) << defects.front();
  Expected<Take> back = ReadBack(glb);
  ASSERT_TRUE(back) << back.error().message;
  ExpectSamePositions(take, *back, 1e-4);
}

TEST(Gltf, RefusesAnInvalidTake) {
  Take take = BodyTake(3);
  take.animation.local_rotations[4] = glm::quat(2, 0, 0, 0);
  std::ostringstream out;
  const Status status = WriteGlb(take, {}, out);
  ASSERT_FALSE(status);
  EXPECT_TRUE(out.str().empty());
}

// --- 2. Structure as tinygltf sees it -------------------------------------------------------------------

TEST(Gltf, FileStructure) {
  const Take take = TranslatingTake();
  const int joints = take.skeleton.JointCount();
  const int frames = take.animation.frame_count;
  const tinygltf::Model model = ParseModel(Written(take, true));
  EXPECT_EQ(model.asset.generator, "vid2rig");
  ASSERT_EQ(model.nodes.size(), size_t(joints + 1));
  for (int j = 0; j < joints; ++j) EXPECT_EQ(model.nodes[j].name, take.skeleton.names[j]);
  for (int j = 1; j < joints; ++j) {
    const auto& children = model.nodes[take.skeleton.parents[j]].children;
    EXPECT_NE(std::find(children.begin(), children.end(), j), children.end()) << take.skeleton.names[j];
  }
  const tinygltf::Node& body = model.nodes[joints];
  EXPECT_EQ(body.mesh, 0);
  EXPECT_EQ(body.skin, 0);
  EXPECT_TRUE(body.translation.empty() && body.rotation.empty() && body.scale.empty() && body.matrix.empty());
  ASSERT_EQ(model.scenes.size(), 1u);
  EXPECT_EQ(model.scenes[0].nodes, (std::vector<int>{0, joints}));

  ASSERT_EQ(model.skins.size(), 1u);
  EXPECT_EQ(model.skins[0].joints.size(), size_t(joints));
  EXPECT_EQ(model.skins[0].skeleton, 0);
  EXPECT_EQ(model.accessors[model.skins[0].inverseBindMatrices].count, size_t(joints));

  ASSERT_EQ(model.animations.size(), 1u);
  const tinygltf::Animation& animation = model.animations[0];
  int animated_translations = 0;  // joints whose translation is not constant (every j % 3 != 0)
  for (int j = 1; j < joints; ++j) animated_translations += j % 3 != 0;
  EXPECT_EQ(animation.channels.size(), size_t(joints + 1 + animated_translations));
  const int input = animation.samplers[0].input;
  for (const auto& sampler : animation.samplers) {
    EXPECT_EQ(sampler.input, input);  // one shared time accessor
    EXPECT_EQ(sampler.interpolation, "LINEAR");
  }
  EXPECT_EQ(model.accessors[input].count, size_t(frames));
  EXPECT_DOUBLE_EQ(model.accessors[input].minValues.at(0), 0.0);
  EXPECT_NEAR(model.accessors[input].maxValues.at(0), (frames - 1) / 30.0, 1e-6);

  const auto& attributes = model.meshes.at(0).primitives.at(0).attributes;
  for (const char* name : {"POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0"}) EXPECT_TRUE(attributes.count(name)) << name;
  EXPECT_EQ(model.accessors[attributes.at("JOINTS_0")].componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE);
  for (const auto& view : model.bufferViews) EXPECT_EQ(view.byteOffset % 4, 0u);
  EXPECT_EQ(model.buffers.size(), 1u);
}

// --- 3. Bind pose -------------------------------------------------------------------------------------

TEST(Gltf, BindPoseMatchesTheRestPoseAndPointsDownEachBone) {
  for (const Take& take : {BodyTake(2), GenericTake(2)}) {
    const Skeleton& s = take.skeleton;
    const tinygltf::Model model = ParseModel(Written(take, true));
    const tinygltf::Accessor& ibm = model.accessors[model.skins.at(0).inverseBindMatrices];
    const tinygltf::BufferView& view = model.bufferViews[ibm.bufferView];
    const unsigned char* data = model.buffers[view.buffer].data.data() + view.byteOffset + ibm.byteOffset;
    const std::vector<glm::vec3> rest = RestJointPositions(s);
    for (int j = 0; j < s.JointCount(); ++j) {
      glm::mat4 node_from_world;
      std::memcpy(glm::value_ptr(node_from_world), data + 64 * j, 64);
      const glm::mat4 world_from_node = glm::inverse(node_from_world);
      EXPECT_LT(glm::length(glm::vec3(world_from_node[3]) - rest[j]), 1e-5) << s.names[j];
      const glm::vec3 y_axis = glm::normalize(glm::vec3(world_from_node[1]));
      const std::vector<int> children = s.Children(j);
      glm::vec3 bone(0);
      for (int c : children) {
        if (glm::length(s.rest_offsets_m[c]) > 1e-6f) {
          bone = s.rest_offsets_m[c];
          break;
        }
      }
      if (glm::length(bone) == 0 && s.end_sites_m[j]) bone = *s.end_sites_m[j];
      if (glm::length(bone) == 0) bone = s.rest_offsets_m[j];
      EXPECT_GT(glm::dot(y_axis, glm::normalize(bone)), 0.9999f) << s.names[j];
    }
  }
}

// --- 4. Assimp ----------------------------------------------------------------------------------------

TEST(Gltf, AssimpImportsTheGlb) {
  const Take take = BodyTake(30);
  const std::string glb = Written(take, true);
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFileFromMemory(glb.data(), glb.size(), 0, "glb");
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_GE(scene->mNumMeshes, 1u);
  EXPECT_GT(scene->mMeshes[0]->mNumBones, 0u);
  EXPECT_LE(scene->mMeshes[0]->mNumBones, unsigned(take.skeleton.JointCount()));
  ASSERT_EQ(scene->mNumAnimations, 1u);
  const aiAnimation* animation = scene->mAnimations[0];
  EXPECT_EQ(animation->mNumChannels, unsigned(take.skeleton.JointCount()));
  const double ticks_per_second = animation->mTicksPerSecond > 0 ? animation->mTicksPerSecond : 1.0;
  EXPECT_NEAR(animation->mDuration / ticks_per_second, 29 / 30.0, 1e-3);
  for (unsigned c = 0; c < animation->mNumChannels; ++c) {
    EXPECT_EQ(animation->mChannels[c]->mNumRotationKeys, 30u) << animation->mChannels[c]->mNodeName.C_Str();
  }
}

// --- 5. Validator -------------------------------------------------------------------------------------

TEST(GltfValidator, CleanOnOurOutputs) {
  ExportOptions no_mesh;
  no_mesh.body_mesh = false;
  for (const std::string& bytes : {Written(BodyTake(), true), Written(BodyTake(), false), Written(GenericTake(), true),
                                   Written(TranslatingTake(), true), Written(BodyTake(1), true),
                                   Written(BodyTake(), true, no_mesh)}) {
    const std::vector<std::string> defects = ValidateGltf(Bytes(bytes));
    EXPECT_TRUE(defects.empty()) << defects.front();
  }
}

TEST(GltfValidator, CleanOnTheSharedRigs) {
  if (!fs::exists(kRigs)) GTEST_SKIP() << "../shared absent: " << kRigs;
  for (const char* name : {"Fox.glb", "CesiumMan.glb", "RiggedSimple.glb", "SimpleSkin.gltf"}) {
    const std::string bytes = ReadFile(kRigs / name);
    ASSERT_FALSE(bytes.empty()) << name;
    const std::vector<std::string> defects = ValidateGltf(Bytes(bytes));
    EXPECT_TRUE(defects.empty()) << name << ": " << defects.front();
  }
}

// Our GLB with one defect planted through tinygltf.
class BrokenGlb : public ::testing::Test {
 protected:
  void SetUp() override { model_ = ParseModel(Written(BodyTake(30), true)); }

  float* Component(int accessor, size_t element, int component) {
    const tinygltf::Accessor& a = model_.accessors[accessor];
    const tinygltf::BufferView& view = model_.bufferViews[a.bufferView];
    const int per_element = a.type == TINYGLTF_TYPE_SCALAR ? 1 : a.type;
    return reinterpret_cast<float*>(model_.buffers[view.buffer].data.data() + view.byteOffset + a.byteOffset) +
           element * per_element + component;
  }
  std::vector<std::string> Defects() { return ValidateGltf(Bytes(SerializeGlb(model_))); }
  static bool Has(const std::vector<std::string>& defects, const std::string& text) {
    return std::any_of(defects.begin(), defects.end(), [&](const std::string& d) { return d.find(text) != std::string::npos; });
  }

  tinygltf::Model model_;
};

TEST_F(BrokenGlb, KeyTimeGoingBackwards) {
  *Component(model_.animations[0].samplers[3].input, 12, 0) = 0.1f;
  const std::vector<std::string> defects = Defects();
  // The 17 samplers share the accessor: one line, not 17.
  const std::string line = fmt::format("animation 0 sampler 0: key times of accessor {} not increasing at key 12",
                                       model_.animations[0].samplers[3].input);
  EXPECT_EQ(defects, std::vector<std::string>{line});
}

TEST_F(BrokenGlb, DenormalisedQuaternion) {
  const auto& sampler = model_.animations[0].samplers[3];
  ASSERT_EQ(model_.animations[0].channels[3].target_path, "rotation");
  for (int c = 0; c < 4; ++c) *Component(sampler.output, 7, c) *= 1.5f;
  const std::vector<std::string> defects = Defects();
  EXPECT_TRUE(Has(defects, "animation 0 sampler 3: rotation at key 7 is not a unit quaternion"))
      << ::testing::PrintToString(defects);
}

TEST_F(BrokenGlb, ANodeCycleThatTheReaderRefuses) {
  // The skin's last joint lists the top of the skin's tree as its child: every structural check passes,
  // the reader's tree does not.
  std::vector<int> parent(model_.nodes.size(), -1);
  for (size_t n = 0; n < model_.nodes.size(); ++n) {
    for (int c : model_.nodes[n].children) parent[c] = static_cast<int>(n);
  }
  int top = model_.skins[0].joints[0];
  while (parent[top] >= 0) top = parent[top];
  model_.nodes[model_.skins[0].joints.back()].children.push_back(top);
  const std::vector<std::string> defects = Defects();
  EXPECT_TRUE(Has(defects, "the node hierarchy has a cycle")) << ::testing::PrintToString(defects);
}

TEST_F(BrokenGlb, KeyTimeBoundsThatAreNotTheKeys) {
  tinygltf::Accessor& times = model_.accessors[model_.animations[0].samplers[0].input];
  ASSERT_EQ(times.maxValues.size(), 1u);
  const double real_max = times.maxValues[0];
  times.maxValues[0] = 99;
  EXPECT_TRUE(Has(Defects(), fmt::format("declares min/max 0/99, its keys span 0/{:g}", real_max)))
      << ::testing::PrintToString(Defects());
  times.maxValues[0] = real_max + 1e-7;  // a tool's rounding is not a defect
  EXPECT_TRUE(Defects().empty()) << ::testing::PrintToString(Defects());
}

TEST_F(BrokenGlb, TooFewInverseBindMatrices) {
  model_.accessors[model_.skins[0].inverseBindMatrices].count -= 1;
  const std::vector<std::string> defects = Defects();
  EXPECT_TRUE(Has(defects, "skin 0: 15 inverseBindMatrices for 16 joints")) << ::testing::PrintToString(defects);
}

TEST_F(BrokenGlb, AccessorPastItsBufferView) {
  const int position = model_.meshes[0].primitives[0].attributes.at("POSITION");
  model_.accessors[position].byteOffset += 12;
  const std::vector<std::string> defects = Defects();
  EXPECT_TRUE(Has(defects, fmt::format("accessor {}:", position))) << ::testing::PrintToString(defects);
  EXPECT_TRUE(Has(defects, "exceed bufferView")) << ::testing::PrintToString(defects);
}

TEST_F(BrokenGlb, DuplicateSkinJointAndBadWeights) {
  model_.skins[0].joints[3] = 2;
  *Component(model_.meshes[0].primitives[0].attributes.at("WEIGHTS_0"), 5, 1) = 0.5f;
  const std::vector<std::string> defects = Defects();
  EXPECT_TRUE(Has(defects, "skin 0: joint node 2 is listed twice")) << ::testing::PrintToString(defects);
  EXPECT_TRUE(Has(defects, "weights of vertex 5 sum to 1.5")) << ::testing::PrintToString(defects);
}

TEST_F(BrokenGlb, SamplerOutputCountAndMissingBounds) {
  auto& animation = model_.animations[0];
  model_.accessors[animation.samplers[0].input].minValues.clear();
  model_.accessors[animation.samplers[2].output].count -= 1;
  const std::vector<std::string> defects = Defects();
  EXPECT_TRUE(Has(defects, "animation 0 sampler 0: key time accessor")) << ::testing::PrintToString(defects);
  EXPECT_TRUE(Has(defects, "animation 0 sampler 2: 29 outputs for 30 keys")) << ::testing::PrintToString(defects);
}

TEST(GltfValidator, NotGltfAtAll) {
  const std::string junk = "this is not a glTF file";
  const std::vector<std::string> defects = ValidateGltf(Bytes(junk));
  ASSERT_EQ(defects.size(), 1u);
  EXPECT_NE(defects[0].find("not a readable glTF file"), std::string::npos) << defects[0];
}

// --- 6. Shared rigs -----------------------------------------------------------------------------------

TEST(Gltf, ReadsTheSharedRigs) {
  if (!fs::exists(kRigs)) GTEST_SKIP() << "../shared absent: " << kRigs;
  struct Rig {
    const char* name;
    int min_joints;
    bool animated;
  };
  for (const Rig& rig : {Rig{"Fox.glb", 20, true}, Rig{"CesiumMan.glb", 19, true}, Rig{"RiggedSimple.glb", 2, true},
                         Rig{"SimpleSkin.gltf", 2, true}}) {
    ImportOptions options;
    options.base_directory = kRigs.string();
    std::ifstream in(kRigs / rig.name, std::ios::binary);
    Expected<Take> take = ReadGltf(in, options);
    ASSERT_TRUE(take) << rig.name << ": " << take.error().message;
    EXPECT_TRUE(take->Validate()) << rig.name;
    EXPECT_GE(take->skeleton.JointCount(), rig.min_joints) << rig.name;
    if (rig.animated) {
      EXPECT_GT(take->animation.frame_count, 1) << rig.name;
    }
    const std::vector<glm::vec3> positions = AllJointPositions(take->skeleton, take->animation);
    glm::vec3 low(INFINITY), high(-INFINITY);
    for (const glm::vec3& p : positions) {
      ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) << rig.name;
      low = glm::min(low, p);
      high = glm::max(high, p);
    }
    // SimpleSkin's two joints coincide: only its rotations move.
    if (std::string(rig.name) != "SimpleSkin.gltf") {
      EXPECT_GT(glm::length(high - low), 0) << rig.name;
    } else {
      float least_dot = 1;
      for (int f = 0; f < take->animation.frame_count; ++f) {
        least_dot = std::min(least_dot, std::abs(glm::dot(take->animation.Rotation(0, 1, 2), take->animation.Rotation(f, 1, 2))));
      }
      EXPECT_LT(least_dot, 0.99f);
    }
    std::printf("%s: %d joints, %d frames at %g fps, extent %.3g x %.3g x %.3g\n", rig.name,
                take->skeleton.JointCount(), take->animation.frame_count, take->animation.fps, high.x - low.x,
                high.y - low.y, high.z - low.z);
    // What we read, we write cleanly.
    const std::string glb = Written(*take, true);
    Keep(fmt::format("vid2rig_reexport_{}.glb", rig.name), glb);
    const std::vector<std::string> defects = ValidateGltf(Bytes(glb));
    EXPECT_TRUE(defects.empty()) << rig.name << ": " << defects.front();
  }
}

TEST(Gltf, CesiumManWalksUpright) {
  if (!fs::exists(kRigs)) GTEST_SKIP() << "../shared absent: " << kRigs;
  std::ifstream in(kRigs / "CesiumMan.glb", std::ios::binary);
  Expected<Take> take = ReadGltf(in, {});
  ASSERT_TRUE(take) << take.error().message;
  // Its armature node turns Z up to Y up; baked in, the rest figure stands about 1.5 m tall along +Y.
  glm::vec3 low(INFINITY), high(-INFINITY);
  for (const glm::vec3& p : RestJointPositions(take->skeleton)) {
    low = glm::min(low, p);
    high = glm::max(high, p);
  }
  EXPECT_GT(high.y - low.y, 1.0f);
  EXPECT_GT(high.y - low.y, 2 * (high.z - low.z));
}

TEST(Gltf, WritesSharedMocapCleanly) {
  if (!fs::exists(kMocap)) GTEST_SKIP() << "../shared absent: " << kMocap;
  for (const char* name : {"05_01.bvh", "131_01.bvh", "002_03.bvh", "dataset-1_walk_normal_001.bvh"}) {
    std::ifstream in(kMocap / name);
    Expected<Take> take = ReadBvh(in, {});
    if (!take) GTEST_SKIP() << "BVH reader not ready: " << name << ": " << take.error().message;
    // "Frame Time: 0.008333" is a rounded 1/120 s; the reader resamples at whole rates, so write those.
    take->animation.fps = std::round(take->animation.fps);
    const std::string glb = Written(*take, true);
    Keep(fmt::format("vid2rig_mocap_{}.glb", name), glb);
    const std::vector<std::string> defects = ValidateGltf(Bytes(glb));
    EXPECT_TRUE(defects.empty()) << name << ": " << defects.front();
    Expected<Take> back = ReadBack(glb);
    ASSERT_TRUE(back) << name << ": " << back.error().message;
    // File units, not metres: compare relative to the figure's size.
    const std::vector<glm::vec3> a = AllJointPositions(take->skeleton, take->animation);
    const std::vector<glm::vec3> b = AllJointPositions(back->skeleton, back->animation);
    ASSERT_EQ(a.size(), b.size()) << name;
    double worst = 0, size = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      worst = std::max<double>(worst, glm::length(a[i] - b[i]));
      size = std::max<double>(size, glm::length(a[i] - a[i % take->skeleton.JointCount()]));
    }
    EXPECT_LT(worst, 1e-5 * std::max(size, 1.0) + 1e-4) << name;
  }
}

// --- Hostile input ------------------------------------------------------------------------------------

TEST(Gltf, SurvivesMutatedFiles) {
  const std::string glb = Written(BodyTake(5), true);
  const std::string gltf = Written(BodyTake(5), false);
  std::mt19937 random(3);
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = trial % 2 ? glb : gltf;
    std::uniform_int_distribution<size_t> where(0, bytes.size() - 1);
    const int flips = 1 + trial % 8;
    for (int k = 0; k < flips; ++k) {
      if (trial % 3 == 0) {
        bytes[where(random)] = "0123456789-e.,[]{}\""[random() % 19];  // mostly JSON-ish damage
      } else {
        bytes[where(random)] = static_cast<char>(random());
      }
    }
    if (trial % 5 == 0) bytes.resize(where(random));
    Expected<Take> take = ReadBack(bytes);
    if (take) {
      EXPECT_TRUE(take->Validate());
    }
    ValidateGltf(Bytes(bytes));
  }
}

TEST(Gltf, RefusesEmptyAndJunkInput) {
  for (const std::string& bytes : {std::string(), std::string("glTF"), std::string("{\"asset\":{\"version\":\"2.0\"}}"),
                                   std::string("{\"asset\":{\"version\":\"2.0\"},\"nodes\":[{\"children\":[1]},{\"children\":[0]}]}")}) {
    Expected<Take> take = ReadBack(bytes);
    ASSERT_FALSE(take) << bytes;
    EXPECT_EQ(take.error().kind, ErrorKind::kInput);
    EXPECT_EQ(take.error().message.find('\n'), std::string::npos) << take.error().message;
  }
}

}  // namespace
}  // namespace vid2rig
