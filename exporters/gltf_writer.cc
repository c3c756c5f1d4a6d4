// glTF writer: joint nodes oriented along their bones, skin, rigid body mesh and one sampled animation.
//
// Our animation has identity rest rotations: world_from_joint W_j(t). Each joint node instead carries a
// constant bind orientation R_j (world frame) whose local +Y points down its bone, which is what
// Blender's importer turns into clean bones. The node's world rotation is N_j = W_j·R_j, so its local
// values are rotation R_p⁻¹·Q_j·R_j and translation R_p⁻¹·offset_j (root: Q_0·R_0 and the root
// translation); world joint positions stay exactly the take's forward kinematics.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <sstream>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtx/quaternion.hpp>
#include <tiny_gltf.h>

#include "exporters/body_mesh.h"
#include "exporters/gltf.h"
#include "exporters/node_tree_internal.h"

namespace vid2rig {
namespace {

constexpr float kMinBoneLengthM = 1e-6f;
constexpr float kTranslationEpsilonM = 1e-6f;

// The rotation taking +Y to `direction` (unit) with the least twist. Bones pointing mostly down turn
// +Y over by a half turn about X first (legs keep local X = subject's left), then take the short arc
// from -Y: the shortest arc from +Y is unstable near -Y.
glm::quat OrientationAlong(const glm::vec3& direction) {
  const glm::vec3 up(0, 1, 0);
  if (direction.y >= -0.5f) return glm::rotation(up, direction);
  const glm::quat flip = glm::angleAxis(glm::pi<float>(), glm::vec3(1, 0, 0));
  return glm::normalize(glm::rotation(-up, direction) * flip);
}

// R_j for every joint: local +Y toward the first child with a bone, else the End Site, else along the
// incoming bone; identity when the joint has nothing to point at.
std::vector<glm::quat> BindOrientations(const Skeleton& skeleton) {
  const int joints = skeleton.JointCount();
  std::vector<glm::quat> world_from_node(joints, glm::quat(1, 0, 0, 0));
  for (int j = 0; j < joints; ++j) {
    std::optional<glm::vec3> direction;
    for (int child : skeleton.Children(j)) {
      if (glm::length(skeleton.rest_offsets_m[child]) > kMinBoneLengthM) {
        direction = skeleton.rest_offsets_m[child];
        break;
      }
    }
    if (!direction && skeleton.end_sites_m[j] && glm::length(*skeleton.end_sites_m[j]) > kMinBoneLengthM) {
      direction = *skeleton.end_sites_m[j];
    }
    if (!direction && j > 0 && glm::length(skeleton.rest_offsets_m[j]) > kMinBoneLengthM) {
      direction = skeleton.rest_offsets_m[j];
    }
    if (direction) world_from_node[j] = OrientationAlong(glm::normalize(*direction));
  }
  return world_from_node;
}

std::vector<double> ToDoubles(const glm::vec3& v) { return {v.x, v.y, v.z}; }
std::vector<double> ToDoubles(const glm::quat& q) { return {q.x, q.y, q.z, q.w}; }

// Appends aligned bufferViews and accessors to the model's single buffer.
class BufferBuilder {
 public:
  explicit BufferBuilder(tinygltf::Model* model) : model_(model) {}

  // A tightly packed accessor over `count` elements of `type` in a bufferView of its own. `target` is
  // TINYGLTF_TARGET_ARRAY_BUFFER / _ELEMENT_ARRAY_BUFFER for mesh data, 0 for animation and skin data.
  template <typename T>
  int Add(std::span<const T> components, int component_type, int type, int target, bool with_bounds) {
    const int per_element = type == TINYGLTF_TYPE_SCALAR ? 1 : type == TINYGLTF_TYPE_MAT4 ? 16 : type;
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bytes_.size();
    view.byteLength = components.size_bytes();
    view.target = target;
    bytes_.resize(bytes_.size() + components.size_bytes());
    std::memcpy(bytes_.data() + view.byteOffset, components.data(), components.size_bytes());
    bytes_.resize((bytes_.size() + 3) / 4 * 4, 0);  // keep the next view 4-byte aligned
    model_->bufferViews.push_back(view);

    tinygltf::Accessor accessor;
    accessor.bufferView = static_cast<int>(model_->bufferViews.size()) - 1;
    accessor.componentType = component_type;
    accessor.type = type;
    accessor.count = components.size() / per_element;
    if (with_bounds) {
      accessor.minValues.assign(per_element, INFINITY);
      accessor.maxValues.assign(per_element, -INFINITY);
      for (size_t i = 0; i < components.size(); ++i) {
        double& low = accessor.minValues[i % per_element];
        double& high = accessor.maxValues[i % per_element];
        low = std::min(low, static_cast<double>(components[i]));
        high = std::max(high, static_cast<double>(components[i]));
      }
    }
    model_->accessors.push_back(accessor);
    return static_cast<int>(model_->accessors.size()) - 1;
  }

  void Finish() {
    tinygltf::Buffer buffer;
    buffer.data = std::move(bytes_);
    model_->buffers.push_back(std::move(buffer));
  }

 private:
  tinygltf::Model* model_;
  std::vector<unsigned char> bytes_;
};

std::span<const float> Floats(const std::vector<glm::vec3>& v) { return {&v[0].x, v.size() * 3}; }
std::span<const float> Floats(const std::vector<glm::quat>& v) { return {&v[0].x, v.size() * 4}; }

// Joint nodes 0..n-1 with their static TRS = the bind pose.
void AddJointNodes(const Skeleton& skeleton, const std::vector<glm::quat>& world_from_node, tinygltf::Model* model) {
  for (int j = 0; j < skeleton.JointCount(); ++j) {
    tinygltf::Node node;
    node.name = skeleton.names[j];
    node.children = skeleton.Children(j);
    const int parent = skeleton.parents[j];
    const glm::quat node_from_parent = parent < 0 ? glm::quat(1, 0, 0, 0) : glm::inverse(world_from_node[parent]);
    node.translation = ToDoubles(node_from_parent * skeleton.rest_offsets_m[j]);
    node.rotation = ToDoubles(glm::normalize(node_from_parent * world_from_node[j]));
    if (skeleton.end_sites_m[j] && node.children.empty()) {  // leaves only, as BVH has them
      // glTF has no End Site: kept in the node's extras, in its own frame, so that reading the file back
      // (ReadGltf) gives the BVH its head top and toes again. Viewers ignore extras.
      const glm::vec3 end_site_in_node = glm::inverse(world_from_node[j]) * *skeleton.end_sites_m[j];
      tinygltf::Value::Array xyz;
      for (int axis = 0; axis < 3; ++axis) xyz.emplace_back(static_cast<double>(end_site_in_node[axis]));
      node.extras = tinygltf::Value(tinygltf::Value::Object{{std::string(node_tree::kEndSiteProperty), tinygltf::Value(xyz)}});
    }
    model->nodes.push_back(std::move(node));
  }
}

// The skin: every joint, with its inverse bind matrix. Written with or without the body mesh, since an
// importer builds its armature from the skin (Blender turns skin-less joint nodes into empties, and its
// FBX export of those then has no skeleton).
void AddSkin(const Skeleton& skeleton, const std::vector<glm::quat>& world_from_node, BufferBuilder* buffers,
             tinygltf::Model* model) {
  const int joints = skeleton.JointCount();
  // inverseBindMatrices: the inverse of each joint node's bind world matrix T(p_j)·R_j, built as
  // R_j⁻¹·T(-p_j) so the bottom row is exactly (0, 0, 0, 1).
  const std::vector<glm::vec3> joint_in_world_m = RestJointPositions(skeleton);
  std::vector<float> inverse_bind(static_cast<size_t>(joints) * 16);
  for (int j = 0; j < joints; ++j) {
    const glm::mat4 node_from_world =
        glm::mat4_cast(glm::inverse(world_from_node[j])) * glm::translate(glm::mat4(1.0f), -joint_in_world_m[j]);
    std::memcpy(&inverse_bind[static_cast<size_t>(j) * 16], &node_from_world[0][0], 16 * sizeof(float));
  }
  tinygltf::Skin skin;
  skin.name = "Armature";
  skin.skeleton = 0;
  for (int j = 0; j < joints; ++j) skin.joints.push_back(j);
  skin.inverseBindMatrices = buffers->Add(std::span<const float>(inverse_bind), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                          TINYGLTF_TYPE_MAT4, 0, false);
  model->skins.push_back(std::move(skin));
}

// The body mesh, skinned by skin 0, and its node.
void AddBody(const Skeleton& skeleton, BufferBuilder* buffers, tinygltf::Model* model) {
  const BodyMesh body = BuildBodyMesh(skeleton);
  if (body.Empty()) return;
  const int joints = skeleton.JointCount();
  const size_t vertices = body.positions_m.size();

  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] =
      buffers->Add(Floats(body.positions_m), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                   TINYGLTF_TARGET_ARRAY_BUFFER, /*with_bounds=*/true);
  primitive.attributes["NORMAL"] = buffers->Add(Floats(body.normals), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  // Rigid weights: one joint at weight 1, the unused slots joint 0 at weight 0.
  std::vector<float> weights(vertices * 4, 0.0f);
  for (size_t v = 0; v < vertices; ++v) weights[v * 4] = 1.0f;
  primitive.attributes["WEIGHTS_0"] = buffers->Add(std::span<const float>(weights), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                   TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  if (joints <= 256) {
    std::vector<uint8_t> slots(vertices * 4, 0);
    for (size_t v = 0; v < vertices; ++v) slots[v * 4] = static_cast<uint8_t>(body.joints[v]);
    primitive.attributes["JOINTS_0"] = buffers->Add(std::span<const uint8_t>(slots), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                                    TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  } else {
    std::vector<uint16_t> slots(vertices * 4, 0);
    for (size_t v = 0; v < vertices; ++v) slots[v * 4] = static_cast<uint16_t>(body.joints[v]);
    primitive.attributes["JOINTS_0"] = buffers->Add(std::span<const uint16_t>(slots), TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                                    TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  }
  if (vertices <= 65535) {
    std::vector<uint16_t> indices(body.indices.begin(), body.indices.end());
    primitive.indices = buffers->Add(std::span<const uint16_t>(indices), TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                     TINYGLTF_TYPE_SCALAR, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, false);
  } else {
    primitive.indices = buffers->Add(std::span<const uint32_t>(body.indices), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                                     TINYGLTF_TYPE_SCALAR, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, false);
  }
  tinygltf::Material material;
  material.name = "Body";
  material.pbrMetallicRoughness.baseColorFactor = {0.8, 0.8, 0.8, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.8;
  model->materials.push_back(material);
  primitive.material = 0;

  tinygltf::Mesh mesh;
  mesh.name = "Body";
  mesh.primitives.push_back(std::move(primitive));
  model->meshes.push_back(std::move(mesh));

  // The skinned mesh node sits at the scene root without a transform of its own (glTF rule).
  tinygltf::Node node;
  node.name = "Body";
  node.mesh = 0;
  node.skin = 0;
  model->nodes.push_back(std::move(node));
}

// Joints whose local translation ever differs from their rest offset; they get translation channels.
std::vector<bool> AnimatedTranslations(const Skeleton& skeleton, const Animation& animation) {
  const int joints = skeleton.JointCount();
  std::vector<bool> animated(joints, false);
  if (animation.local_translations_m.empty()) return animated;
  for (int f = 0; f < animation.frame_count; ++f) {
    for (int j = 1; j < joints; ++j) {
      const glm::vec3& t = animation.local_translations_m[static_cast<size_t>(f) * joints + j];
      if (glm::length(t - skeleton.rest_offsets_m[j]) > kTranslationEpsilonM) animated[j] = true;
    }
  }
  return animated;
}

void AddChannel(int output, int node, const char* path, int input, tinygltf::Animation* animation) {
  tinygltf::AnimationSampler sampler;
  sampler.input = input;
  sampler.output = output;
  sampler.interpolation = "LINEAR";
  animation->samplers.push_back(sampler);
  tinygltf::AnimationChannel channel;
  channel.sampler = static_cast<int>(animation->samplers.size()) - 1;
  channel.target_node = node;
  channel.target_path = path;
  animation->channels.push_back(channel);
}

void AddAnimation(const Take& take, const std::vector<glm::quat>& world_from_node, BufferBuilder* buffers,
                  tinygltf::Model* model) {
  const Skeleton& skeleton = take.skeleton;
  const Animation& motion = take.animation;
  const int joints = skeleton.JointCount();
  const int frames = motion.frame_count;
  if (frames == 0) return;

  tinygltf::Animation animation;
  animation.name = "take";
  std::vector<float> times(frames);
  for (int f = 0; f < frames; ++f) times[f] = static_cast<float>(f / motion.fps);
  const int input = buffers->Add(std::span<const float>(times), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 0,
                                 /*with_bounds=*/true);

  AddChannel(buffers->Add(Floats(motion.root_translations_m), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 0, false),
             0, "translation", input, &animation);

  std::vector<glm::quat> node_rotations(frames);
  for (int j = 0; j < joints; ++j) {
    const int parent = skeleton.parents[j];
    const glm::quat node_from_parent = parent < 0 ? glm::quat(1, 0, 0, 0) : glm::inverse(world_from_node[parent]);
    for (int f = 0; f < frames; ++f) {
      glm::quat q = glm::normalize(node_from_parent * motion.Rotation(f, j, joints) * world_from_node[j]);
      if (f > 0 && glm::dot(q, node_rotations[f - 1]) < 0) q = -q;  // hemisphere-continuous for LINEAR
      node_rotations[f] = q;
    }
    AddChannel(buffers->Add(Floats(node_rotations), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 0, false), j,
               "rotation", input, &animation);
  }

  const std::vector<bool> animated = AnimatedTranslations(skeleton, motion);
  std::vector<glm::vec3> node_translations(frames);
  for (int j = 1; j < joints; ++j) {
    if (!animated[j]) continue;
    const glm::quat node_from_parent = glm::inverse(world_from_node[skeleton.parents[j]]);
    for (int f = 0; f < frames; ++f) {
      node_translations[f] = node_from_parent * motion.local_translations_m[static_cast<size_t>(f) * joints + j];
    }
    AddChannel(buffers->Add(Floats(node_translations), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 0, false), j,
               "translation", input, &animation);
  }
  model->animations.push_back(std::move(animation));
}

Expected<tinygltf::Model> BuildModel(const Take& take, const ExportOptions& options) {
  if (auto valid = take.Validate(); !valid) return std::unexpected(valid.error());
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "vid2rig";
  const std::vector<glm::quat> world_from_node = BindOrientations(take.skeleton);
  BufferBuilder buffers(&model);
  AddJointNodes(take.skeleton, world_from_node, &model);
  AddSkin(take.skeleton, world_from_node, &buffers, &model);
  if (options.body_mesh) AddBody(take.skeleton, &buffers, &model);
  AddAnimation(take, world_from_node, &buffers, &model);
  buffers.Finish();

  tinygltf::Scene scene;
  scene.name = "Scene";
  scene.nodes.push_back(0);
  if (static_cast<int>(model.nodes.size()) > take.skeleton.JointCount()) scene.nodes.push_back(take.skeleton.JointCount());
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  return model;
}

Status Write(const Take& take, const ExportOptions& options, bool binary, std::ostream& out) {
  Expected<tinygltf::Model> model = BuildModel(take, options);
  if (!model) return std::unexpected(model.error());
  try {
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&*model, out, /*prettyPrint=*/!binary, binary)) {
      return MakeError(ErrorKind::kOutput, "could not write the glTF stream");
    }
  } catch (const std::exception& e) {
    return MakeError(ErrorKind::kOutput, fmt::format("glTF writer failed: {}", e.what()));
  }
  out.flush();
  if (!out) return MakeError(ErrorKind::kOutput, "glTF output stream failed");
  return {};
}

}  // namespace

Status WriteGlb(const Take& take, const ExportOptions& options, std::ostream& out) {
  return Write(take, options, /*binary=*/true, out);
}

Status WriteGltf(const Take& take, const ExportOptions& options, std::ostream& out) {
  return Write(take, options, /*binary=*/false, out);
}

}  // namespace vid2rig
