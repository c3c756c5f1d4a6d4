#include "exporters/fbx.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>
#include <sstream>

#include <fmt/format.h>

#include <gtest/gtest.h>

#include "exporters/registry.h"
#include "exporters/test_files.h"
#include "exporters/validator.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

namespace fs = std::filesystem;

// Ten frames of the bundled sample's conversion (tests/data/README.md): the BVH, and the FBX that
// `vid2rig convert walk10.bvh -o walk10.fbx --no-mesh` wrote from it through Blender.
const fs::path kFixtures = fs::path(VID2RIG_SOURCE_DIR) / "tests" / "data" / "fbx";

Take Imported(const fs::path& path) {
  Expected<Take> take = ImportFile(path, ImportOptions{});
  EXPECT_TRUE(take) << take.error().message;
  return take ? *take : Take{};
}

Expected<Take> FbxFromBytes(const std::string& bytes) {
  std::istringstream in(bytes);
  return ReadFbx(in, ImportOptions{});
}

std::vector<uint8_t> Bytes(const std::string& s) { return {s.begin(), s.end()}; }

// Sets a GlobalSettings property of a binary FBX in place: the record is the name, three more strings
// (type, label, flags), then the value, 'I' + int32 or 'D' + double.
void SetSetting(std::string* fbx, const std::string& name, double value) {
  const std::string key = std::string(1, static_cast<char>(name.size())) + std::string(3, '\0') + name + "S";
  size_t at = fbx->find(key);
  ASSERT_NE(at, std::string::npos) << name;
  at += key.size() - 1;
  for (int s = 0; s < 3; ++s) {  // after the name: type, label and flags
    ASSERT_EQ((*fbx)[at], 'S') << name;
    uint32_t length;
    std::memcpy(&length, fbx->data() + at + 1, 4);
    at += 5 + length;
  }
  if ((*fbx)[at] == 'I') {
    const int32_t v = static_cast<int32_t>(value);
    std::memcpy(fbx->data() + at + 1, &v, 4);
  } else {
    ASSERT_EQ((*fbx)[at], 'D') << name;
    std::memcpy(fbx->data() + at + 1, &value, 8);
  }
}


// A small ASCII FBX 7.4 leg with exact truth: Hips (0, 100, 0) cm, LeftUpLeg (10, -5, 0) below it,
// LeftFoot (0, -90, 0), LeftToe_End (0, -5, 10), every node a LimbNode; one node turns about its Y axis
// through `degrees` at `frames`. Optionally a mesh skinned to the four bones, one vertex per bone (the
// toe's weighed `toe_weight`, 0 for none).
struct AsciiLeg {
  int up = 1, up_sign = 1, front = 2, front_sign = 1, coord = 0, coord_sign = 1;
  double unit_cm = 1.0;
  std::optional<int> time_mode;  // FBX TimeMode: 11 is 24 fps; none leaves Assimp counting seconds
  double key_fps = 30;           // of the key times below
  std::vector<double> frames = {0, 1, 2};
  std::vector<double> degrees = {0, 45, 90};
  std::string animated = "LeftUpLeg";
  std::string foot_name = "LeftFoot";
  bool skin = false;
  double toe_weight = 1;
  bool every_axis = false;  // key X and Z too (with 0): what a baked export writes
  double static_upper_leg_degrees = 0;  // the upper leg's static turn about Y (the pose the file is saved in)
  double static_foot_degrees = 0;       // the foot's
  bool foot_cluster = true;             // with a skin: false leaves the foot out of it (Maya: bones that deform)
  bool toe_cluster = true;              // with a skin: false leaves the toe out (Mixamo's *_End leaves)

  std::string Text() const {
    constexpr long long kTicksPerSecond = 46186158000;  // FBX time unit
    const std::string names[4] = {"Hips", "LeftUpLeg", foot_name, "LeftToe_End"};
    const char* offsets[4] = {"0,100,0", "10,-5,0", "0,-90,0", "0,-5,10"};
    std::string objects, links = "\tC: \"OO\",1000,0\n";
    int animated_id = 0;
    for (int i = 0; i < 4; ++i) {
      const double static_degrees = i == 1 ? static_upper_leg_degrees : i == 2 ? static_foot_degrees : 0;
      const std::string turn =
          static_degrees != 0
              ? fmt::format("\t\t\tP: \"Lcl Rotation\", \"Lcl Rotation\", \"\", \"A\",0,{},0\n", static_degrees)
              : std::string();
      objects += fmt::format("\tModel: {}, \"Model::{}\", \"LimbNode\" {{\n\t\tVersion: 232\n\t\tProperties70:  {{\n"
                             "\t\t\tP: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",{}\n{}\t\t}}\n\t}}\n",
                             1000 + i, names[i], offsets[i], turn);
      if (i > 0) links += fmt::format("\tC: \"OO\",{},{}\n", 1000 + i, 999 + i);
      if (names[i] == animated) animated_id = 1000 + i;
    }
    std::string times, values;
    for (size_t k = 0; k < frames.size(); ++k) {
      times += fmt::format("{}{}", k ? "," : "", std::llround(frames[k] * kTicksPerSecond / key_fps));
      values += fmt::format("{}{}", k ? "," : "", degrees[k]);
    }
    objects += fmt::format(
        "\tAnimationStack: 2000, \"AnimStack::Take\", \"\" {{\n\t}}\n"
        "\tAnimationLayer: 2001, \"AnimLayer::Base\", \"\" {{\n\t}}\n"
        "\tAnimationCurveNode: 2002, \"AnimCurveNode::R\", \"\" {{\n\t\tProperties70:  {{\n"
        "\t\t\tP: \"d|X\", \"Number\", \"\", \"A\",0\n\t\t\tP: \"d|Y\", \"Number\", \"\", \"A\",0\n"
        "\t\t\tP: \"d|Z\", \"Number\", \"\", \"A\",0\n\t\t}}\n\t}}\n"
        "\tAnimationCurve: 2003, \"AnimCurve::\", \"\" {{\n\t\tDefault: 0\n\t\tKeyVer: 4008\n"
        "\t\tKeyTime: *{0} {{\n\t\t\ta: {1}\n\t\t}}\n\t\tKeyValueFloat: *{0} {{\n\t\t\ta: {2}\n\t\t}}\n"
        "\t\tKeyAttrFlags: *1 {{\n\t\t\ta: 24836\n\t\t}}\n\t\tKeyAttrDataFloat: *4 {{\n\t\t\ta: 0,0,255790911,0\n\t\t}}\n"
        "\t\tKeyAttrRefCount: *1 {{\n\t\t\ta: {0}\n\t\t}}\n\t}}\n",
        frames.size(), times, values);
    links += fmt::format("\tC: \"OO\",2001,2000\n\tC: \"OO\",2002,2001\n\tC: \"OP\",2002,{}, \"Lcl Rotation\"\n"
                         "\tC: \"OP\",2003,2002, \"d|Y\"\n", animated_id);
    if (every_axis) {
      std::string zeros;
      for (size_t k = 0; k < frames.size(); ++k) zeros += k ? ",0" : "0";
      for (int axis : {0, 2}) {
        objects += fmt::format("\tAnimationCurve: {}, \"AnimCurve::\", \"\" {{\n\t\tDefault: 0\n\t\tKeyVer: 4008\n"
                               "\t\tKeyTime: *{} {{\n\t\t\ta: {}\n\t\t}}\n\t\tKeyValueFloat: *{} {{\n\t\t\ta: {}\n\t\t}}\n"
                               "\t\tKeyAttrFlags: *1 {{\n\t\t\ta: 24836\n\t\t}}\n\t\tKeyAttrDataFloat: *4 {{\n"
                               "\t\t\ta: 0,0,255790911,0\n\t\t}}\n\t\tKeyAttrRefCount: *1 {{\n\t\t\ta: {}\n\t\t}}\n\t}}\n",
                               2004 + axis, frames.size(), times, frames.size(), zeros, frames.size());
        links += fmt::format("\tC: \"OP\",{},2002, \"d|{}\"\n", 2004 + axis, axis == 0 ? 'X' : 'Z');
      }
    }
    if (skin) {
      // The bind pose: every bone at its place in the leg as drawn above, not turned. As Blender and Maya
      // write it, TransformLink is the bone's bind world and Transform the mesh in the bone's frame (its
      // inverse here, the mesh at the origin), which is what Assimp takes as the offset matrix.
      const char* bind_at[4] = {"0,100,0", "10,95,0", "10,5,0", "10,0,10"};
      const char* mesh_in_bone[4] = {"0,-100,0", "-10,-95,0", "-10,-5,0", "-10,0,-10"};
      objects += "\tGeometry: 4000, \"Geometry::Body\", \"Mesh\" {\n\t\tVertices: *12 {\n"
                 "\t\t\ta: 0,100,0,10,95,0,10,5,0,10,0,10\n\t\t}\n\t\tPolygonVertexIndex: *4 {\n\t\t\ta: 0,1,2,-4\n"
                 "\t\t}\n\t\tGeometryVersion: 124\n\t}\n\tModel: 4001, \"Model::Body\", \"Mesh\" {\n\t\tVersion: 232\n"
                 "\t}\n\tDeformer: 4002, \"Deformer::Skin\", \"Skin\" {\n\t\tVersion: 101\n\t}\n";
      links += "\tC: \"OO\",4001,0\n\tC: \"OO\",4000,4001\n\tC: \"OO\",4002,4000\n";
      for (int i = 0; i < 4; ++i) {
        if ((i == 2 && !foot_cluster) || (i == 3 && !toe_cluster)) continue;
        const double weight = i == 3 ? toe_weight : 1.0;
        const std::string weights = weight > 0 ? fmt::format("\t\tIndexes: *1 {{\n\t\t\ta: {}\n\t\t}}\n\t\tWeights: *1 {{\n"
                                                             "\t\t\ta: {}\n\t\t}}\n", i, weight)
                                               : "\t\tIndexes: *0 {\n\t\t\ta: \n\t\t}\n\t\tWeights: *0 {\n\t\t\ta: \n\t\t}\n";
        objects += fmt::format("\tDeformer: {}, \"SubDeformer::{}\", \"Cluster\" {{\n\t\tVersion: 100\n{}"
                               "\t\tTransform: *16 {{\n\t\t\ta: 1,0,0,0,0,1,0,0,0,0,1,0,{},1\n\t\t}}\n"
                               "\t\tTransformLink: *16 {{\n\t\t\ta: 1,0,0,0,0,1,0,0,0,0,1,0,{},1\n\t\t}}\n\t}}\n",
                               4100 + i, names[i], weights, mesh_in_bone[i], bind_at[i]);
        links += fmt::format("\tC: \"OO\",{},4002\n\tC: \"OO\",{},{}\n", 4100 + i, 1000 + i, 4100 + i);
      }
    }
    const std::string time_mode_line =
        time_mode ? fmt::format("\t\tP: \"TimeMode\", \"enum\", \"\", \"\",{}\n", *time_mode) : std::string();
    return fmt::format(
        "; FBX 7.4.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 7400\n}}\n"
        "GlobalSettings:  {{\n\tVersion: 1000\n\tProperties70:  {{\n"
        "\t\tP: \"UpAxis\", \"int\", \"Integer\", \"\",{}\n\t\tP: \"UpAxisSign\", \"int\", \"Integer\", \"\",{}\n"
        "\t\tP: \"FrontAxis\", \"int\", \"Integer\", \"\",{}\n\t\tP: \"FrontAxisSign\", \"int\", \"Integer\", \"\",{}\n"
        "\t\tP: \"CoordAxis\", \"int\", \"Integer\", \"\",{}\n\t\tP: \"CoordAxisSign\", \"int\", \"Integer\", \"\",{}\n"
        "\t\tP: \"UnitScaleFactor\", \"double\", \"Number\", \"\",{}\n{}\t}}\n}}\n"
        "Objects:  {{\n{}}}\nConnections:  {{\n{}}}\n",
        up, up_sign, front, front_sign, coord, coord_sign, unit_cm, time_mode_line, objects, links);
  }
};

// The toe of the leg, metres, when the upper leg has turned `degrees` about Y.
glm::vec3 ToeM(double degrees) {
  const double a = degrees * M_PI / 180;
  return 0.01f * glm::vec3(10 + 10 * std::sin(a), 0, 10 * std::cos(a));
}

// Every joint position of a take, [frame * joints + joint].
std::vector<glm::vec3> Positions(const Expected<Take>& take) {
  EXPECT_TRUE(take) << take.error().message;
  return take ? AllJointPositions(take->skeleton, take->animation) : std::vector<glm::vec3>{};
}

double WorstDistance(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) worst = std::max<double>(worst, glm::length(a[i] - b[i]));
  return worst;
}

TEST(Fbx, OurFileReadsBackToTheTakeItWasWrittenFrom) {
  const Take bvh = Imported(kFixtures / "walk10.bvh");
  const Take fbx = Imported(kFixtures / "walk10.fbx");
  EXPECT_TRUE(body::IsBodyModel(fbx.skeleton));
  EXPECT_EQ(fbx.skeleton.names, bvh.skeleton.names);
  EXPECT_EQ(fbx.skeleton.parents, bvh.skeleton.parents);
  EXPECT_EQ(fbx.animation.frame_count, 10);
  EXPECT_DOUBLE_EQ(fbx.animation.fps, 30.0);
  // Metres and Y up from the file's own settings (Blender writes centimetres with a 100x armature).
  EXPECT_LT(WorstDistance(AllJointPositions(fbx.skeleton, fbx.animation), AllJointPositions(bvh.skeleton, bvh.animation)),
            1e-4);
  // The bones keep their lengths. The rest pose itself is the nodes' static transforms, which Blender
  // writes in the pose of the scene's frame, not the T-pose (a skin-less FBX keeps no bind pose).
  for (int j = 1; j < bvh.skeleton.JointCount(); ++j) {
    EXPECT_NEAR(glm::length(fbx.skeleton.rest_offsets_m[j]), glm::length(bvh.skeleton.rest_offsets_m[j]), 1e-4)
        << bvh.skeleton.names[j];
  }
}

TEST(Fbx, AxesAndUnitsAreTheFilesOwn) {
  const std::string original = testing::ReadText(kFixtures / "walk10.fbx");
  Expected<Take> as_written = FbxFromBytes(original);
  ASSERT_TRUE(as_written) << as_written.error().message;
  const std::vector<glm::vec3> y_up = AllJointPositions(as_written->skeleton, as_written->animation);

  // The same numbers declared Z up with -Y toward the viewer (3ds Max's axes): file z is our y.
  std::string z_up = original;
  SetSetting(&z_up, "UpAxis", 2);
  SetSetting(&z_up, "FrontAxis", 1);
  SetSetting(&z_up, "FrontAxisSign", -1);
  Expected<Take> turned = FbxFromBytes(z_up);
  ASSERT_TRUE(turned) << turned.error().message;
  std::vector<glm::vec3> expected;
  for (const glm::vec3& p : y_up) expected.push_back({p.x, p.z, -p.y});
  EXPECT_LT(WorstDistance(AllJointPositions(turned->skeleton, turned->animation), expected), 1e-4);

  // Inches (2.54 cm a unit) instead of centimetres; an explicit unit overrides the file's.
  std::string inches = original;
  SetSetting(&inches, "UnitScaleFactor", 2.54);
  Expected<Take> scaled = FbxFromBytes(inches);
  ASSERT_TRUE(scaled) << scaled.error().message;
  expected.clear();
  for (const glm::vec3& p : y_up) expected.push_back(2.54f * p);
  EXPECT_LT(WorstDistance(AllJointPositions(scaled->skeleton, scaled->animation), expected), 1e-3);
  ImportOptions metres;
  metres.metres_per_unit = 0.01;
  std::istringstream in(inches);
  Expected<Take> overridden = ReadFbx(in, metres);
  ASSERT_TRUE(overridden) << overridden.error().message;
  EXPECT_LT(WorstDistance(AllJointPositions(overridden->skeleton, overridden->animation), y_up), 1e-4);
}

TEST(Fbx, ValidatorPassesOursAndReportsBrokenFiles) {
  const std::string original = testing::ReadText(kFixtures / "walk10.fbx");
  EXPECT_TRUE(ValidateFbx(Bytes(original)).empty());
  Expected<std::vector<std::string>> through_file = ValidateFile(kFixtures / "walk10.fbx");
  ASSERT_TRUE(through_file) << through_file.error().message;
  EXPECT_TRUE(through_file->empty());
  // Cut off, or not FBX at all: one clear defect each, and the reader refuses them as bad input.
  for (const std::string& broken : {original.substr(0, original.size() / 2), std::string("Kaydara FBX Binary  \0junk", 25),
                                    std::string(4096, 'x')}) {
    const std::vector<std::string> defects = ValidateFbx(Bytes(broken));
    ASSERT_FALSE(defects.empty());
    EXPECT_NE(defects.front().find("FBX"), std::string::npos) << defects.front();
    Expected<Take> take = FbxFromBytes(broken);
    ASSERT_FALSE(take);
    EXPECT_EQ(take.error().kind, ErrorKind::kInput);
  }
  EXPECT_FALSE(ValidateFbx({}).empty());
}


TEST(Fbx, ASyntheticLegReadsToItsKnownPositions) {
  Expected<Take> take = FbxFromBytes(AsciiLeg{}.Text());
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_EQ(take->skeleton.names, (std::vector<std::string>{"Hips", "LeftUpLeg", "LeftFoot", "LeftToe_End"}));
  ASSERT_EQ(take->animation.frame_count, 3);
  EXPECT_DOUBLE_EQ(take->animation.fps, 30.0);
  const std::vector<glm::vec3> p = Positions(take);
  for (int f = 0; f < 3; ++f) {
    EXPECT_LT(glm::length(p[f * 4 + 3] - ToeM(45.0 * f)), 1e-5) << "frame " << f;
    EXPECT_LT(glm::length(p[f * 4 + 0] - glm::vec3(0, 1, 0)), 1e-6);
  }
}

TEST(Fbx, EveryAxisSettingIsTheFilesOwn) {
  const std::vector<glm::vec3> y_up = Positions(FbxFromBytes(AsciiLeg{}.Text()));
  ASSERT_FALSE(y_up.empty());
  struct Case {
    const char* name;
    AsciiLeg leg;
    glm::vec3 (*ours)(glm::vec3);  // our position of a point the Y-up file has at p
  };
  std::vector<Case> cases;
  AsciiLeg max;  // 3ds Max: Z up, -Y toward the viewer
  max.up = 2, max.front = 1, max.front_sign = -1;
  cases.push_back({"Z up", max, [](glm::vec3 p) { return glm::vec3(p.x, p.z, -p.y); }});
  AsciiLeg turned;  // Y up, -Z toward the viewer, -X the third axis: a half turn about Y
  turned.front_sign = -1, turned.coord_sign = -1;
  cases.push_back({"turned", turned, [](glm::vec3 p) { return glm::vec3(-p.x, p.y, -p.z); }});
  AsciiLeg left_handed;  // DirectX: Y up, +Z toward the viewer, -X: a mirror, kept
  left_handed.coord_sign = -1;
  cases.push_back({"left-handed", left_handed, [](glm::vec3 p) { return glm::vec3(-p.x, p.y, p.z); }});
  AsciiLeg down;  // Y down
  down.up_sign = -1, down.coord_sign = -1;
  cases.push_back({"Y down", down, [](glm::vec3 p) { return glm::vec3(-p.x, -p.y, p.z); }});
  for (const Case& c : cases) {
    const std::vector<glm::vec3> read = Positions(FbxFromBytes(c.leg.Text()));
    std::vector<glm::vec3> expected;
    for (const glm::vec3& p : y_up) expected.push_back(c.ours(p));
    EXPECT_LT(WorstDistance(read, expected), 1e-5) << c.name;
  }
  AsciiLeg inconsistent;
  inconsistent.front = 1;  // up and front both Y
  Expected<Take> refused = FbxFromBytes(inconsistent.Text());
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("axes are inconsistent"), std::string::npos) << refused.error().message;
}

TEST(Fbx, TheFilesFrameRateIsKeptBetweenSparseKeys) {
  AsciiLeg leg;
  leg.time_mode = 11;  // 24 fps
  leg.key_fps = 24;
  leg.frames = {0, 10, 24};
  leg.degrees = {0, 45, 90};
  Expected<Take> take = FbxFromBytes(leg.Text());
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_DOUBLE_EQ(take->animation.fps, 24.0);
  ASSERT_EQ(take->animation.frame_count, 25);  // every frame from the first key to the last
  const std::vector<glm::vec3> p = Positions(take);
  EXPECT_LT(glm::length(p[10 * 4 + 3] - ToeM(45)), 1e-5);
  EXPECT_LT(glm::length(p[24 * 4 + 3] - ToeM(90)), 1e-5);
  EXPECT_LT(glm::length(p[5 * 4 + 3] - ToeM(22.5)), 1e-5);  // between keys, interpolated
}

TEST(Fbx, AOneFrameBakeKeepsItsUnkeyedBones) {
  AsciiLeg leg;  // only the foot keyed, once: Assimp's default would drop the curve and the skeleton with it
  leg.animated = "LeftFoot";
  leg.frames = {0};
  leg.degrees = {0};
  leg.every_axis = true;
  Expected<Take> take = FbxFromBytes(leg.Text());
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_EQ(take->skeleton.names, (std::vector<std::string>{"Hips", "LeftUpLeg", "LeftFoot", "LeftToe_End"}));
  EXPECT_EQ(take->animation.frame_count, 1);
  EXPECT_LT(glm::length(Positions(take)[3] - ToeM(0)), 1e-5);
}

TEST(Fbx, ANameThatSeveralNodesShareIsRefused) {
  AsciiLeg leg;  // the foot renamed Hips and keyed: which Hips moves?
  leg.foot_name = "Hips";
  leg.animated = "Hips";
  Expected<Take> take = FbxFromBytes(leg.Text());
  ASSERT_FALSE(take);
  EXPECT_EQ(take.error().kind, ErrorKind::kInput);
  EXPECT_NE(take.error().message.find("several nodes"), std::string::npos) << take.error().message;
  const std::vector<std::string> defects = ValidateFbx(Bytes(leg.Text()));
  ASSERT_FALSE(defects.empty());
  EXPECT_NE(defects.front().find("several nodes"), std::string::npos) << defects.front();
}

TEST(Fbx, TheSkinsBonesAreTheJointsItsBindPoseTheRestAndItsWeightsAreChecked) {
  AsciiLeg leg;
  leg.skin = true;
  leg.static_foot_degrees = 30;  // saved mid-motion, as Blender saves the scene's frame; the foot is not keyed
  leg.toe_weight = 0;            // a vertex no bone weighs is legal
  EXPECT_TRUE(ValidateFbx(Bytes(leg.Text())).empty());
  Expected<Take> take = FbxFromBytes(leg.Text());
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_EQ(take->skeleton.JointCount(), 4);
  // Frames start from the saved pose (the foot's 30 degrees stay), the rest is the bind pose: the toe 5 cm
  // below and 10 cm in front of the foot, not 5 cm aside and 8.7 cm in front as saved.
  for (int f = 0; f < 3; ++f) EXPECT_LT(glm::length(Positions(take)[f * 4 + 3] - ToeM(45.0 * f + 30)), 1e-5) << f;
  EXPECT_LT(glm::length(take->skeleton.rest_offsets_m[3] - glm::vec3(0, -0.05f, 0.10f)), 1e-6);
  leg.toe_weight = 0.5;  // one weighed half: not a skin
  const std::vector<std::string> defects = ValidateFbx(Bytes(leg.Text()));
  ASSERT_EQ(defects.size(), 1u);
  EXPECT_NE(defects[0].find("sum to 0.5"), std::string::npos) << defects[0];
}


TEST(Fbx, ALeafNodeTheSkinLeavesOutIsItsJointsEndSite) {
  // Mixamo's HeadTop_End: a node under the last bone, in no cluster. It is the foot's End Site, not lost.
  AsciiLeg leg;
  leg.skin = true;
  leg.toe_cluster = false;
  Expected<Take> take = FbxFromBytes(leg.Text());
  ASSERT_TRUE(take) << take.error().message;
  const Skeleton& skeleton = take->skeleton;
  ASSERT_EQ(skeleton.names, (std::vector<std::string>{"Hips", "LeftUpLeg", "LeftFoot"}));
  ASSERT_TRUE(skeleton.end_sites_m[2]);
  EXPECT_LT(glm::length(*skeleton.end_sites_m[2] - glm::vec3(0, -0.05f, 0.1f)), 1e-6f);
  EXPECT_FALSE(skeleton.end_sites_m[0] || skeleton.end_sites_m[1]);
  // As a joint (in the skin), it is a joint and no End Site.
  leg.toe_cluster = true;
  take = FbxFromBytes(leg.Text());
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_EQ(take->skeleton.JointCount(), 4);
  EXPECT_FALSE(take->skeleton.end_sites_m[2]);
}

TEST(Fbx, ABoneTheSkinLeavesOutKeepsItsPlaceInTheBindPose) {
  AsciiLeg leg;  // the upper leg bound unturned but saved turned; the foot not in the skin
  leg.skin = true;
  leg.foot_cluster = false;
  leg.static_upper_leg_degrees = 30;
  Expected<Take> take = FbxFromBytes(leg.Text());
  ASSERT_TRUE(take) << take.error().message;
  ASSERT_EQ(take->skeleton.JointCount(), 4);
  // The foot's bind place hangs from the upper leg's bind pose, not from its saved turn.
  EXPECT_LT(glm::length(take->skeleton.rest_offsets_m[2] - glm::vec3(0, -0.90f, 0)), 1e-6);
  EXPECT_LT(glm::length(take->skeleton.rest_offsets_m[3] - glm::vec3(0, -0.05f, 0.10f)), 1e-6);
  for (int f = 0; f < 3; ++f) EXPECT_LT(glm::length(Positions(take)[f * 4 + 3] - ToeM(45.0 * f)), 1e-5) << f;
  EXPECT_TRUE(take->animation.local_translations_m.empty());  // bones keep their lengths: no moving offsets
}

TEST(Fbx, SkinBonesOfOneSharedNameAreRefusedNotACrash) {
  AsciiLeg leg;  // Assimp 5.2.5 made the two clusters one bone and freed it twice (an abort)
  leg.skin = true;
  leg.foot_name = "Hips";
  Expected<Take> take = FbxFromBytes(leg.Text());
  ASSERT_FALSE(take);
  EXPECT_NE(take.error().message.find("several nodes"), std::string::npos) << take.error().message;
  EXPECT_FALSE(ValidateFbx(Bytes(leg.Text())).empty());
}

TEST(Fbx, KeysDenserThanTheDeclaredRateAreSamplesOfTheirOwnAndNtscIsExact) {
  AsciiLeg capture;  // 120 Hz keys in a scene that says 30 fps
  capture.time_mode = 6;
  capture.key_fps = 120;
  capture.frames = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  capture.degrees = {0, 10, 20, 30, 40, 50, 60, 70, 80};
  Expected<Take> take = FbxFromBytes(capture.Text());
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_DOUBLE_EQ(take->animation.fps, 120.0);
  EXPECT_EQ(take->animation.frame_count, 9);
  AsciiLeg ntsc;  // TimeMode 9: NTSC full frame, which Assimp gives as 29.9700262
  ntsc.time_mode = 9;
  ntsc.key_fps = 30000.0 / 1001;
  Expected<Take> video = FbxFromBytes(ntsc.Text());
  ASSERT_TRUE(video) << video.error().message;
  EXPECT_DOUBLE_EQ(video->animation.fps, 30000.0 / 1001);
  EXPECT_EQ(video->animation.frame_count, 3);
}

TEST(Fbx, AHierarchyTensOfThousandsDeepIsReadNotACrash) {
  // Assimp's parser recursed once per level and overflowed the stack at about 15 000 (SIGSEGV).
  constexpr int kDepth = 15000;
  constexpr int kFirstId = 100000;  // clear of the animation's object ids (2000-2003)
  std::string objects, links = fmt::format("\tC: \"OO\",{},0\n", kFirstId);
  for (int i = 0; i < kDepth; ++i) {
    objects += fmt::format("\tModel: {}, \"Model::J{}\", \"LimbNode\" {{\n\t\tVersion: 232\n\t\tProperties70:  {{\n"
                           "\t\t\tP: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",0,1,0\n\t\t}}\n\t}}\n", kFirstId + i, i);
    if (i > 0) links += fmt::format("\tC: \"OO\",{},{}\n", kFirstId + i, kFirstId + i - 1);
  }
  AsciiLeg leg;
  std::string text = leg.Text();
  // The leg's header and animation curve, the curve moved onto the chain's first joint.
  const size_t objects_at = text.find("Objects:"), stack = text.find("\tAnimationStack");
  const size_t end = text.find("}\nConnections:");
  text = fmt::format("{}Objects:  {{\n{}{}}}\nConnections:  {{\n{}\tC: \"OO\",2001,2000\n\tC: \"OO\",2002,2001\n"
                     "\tC: \"OP\",2002,{}, \"Lcl Rotation\"\n\tC: \"OP\",2003,2002, \"d|Y\"\n}}\n",
                     text.substr(0, objects_at), objects, text.substr(stack, end - stack), links, kFirstId);
  Expected<Take> take = FbxFromBytes(text);
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_EQ(take->skeleton.JointCount(), kDepth);
  const std::vector<std::string> defects = ValidateFbx(Bytes(text));
  EXPECT_TRUE(defects.empty()) << defects.front();
}

TEST(Fbx, TheRegistryReadsFbxByExtension) {
  const ImporterEntry* importer = FindImporterByExtension(".FBX");
  ASSERT_NE(importer, nullptr);
  EXPECT_EQ(importer->read, &ReadFbx);
  EXPECT_FALSE(importer->file_units_unknown);  // the file says its units and axes
}

TEST(Fbx, MissingBlenderIsAClearOutputError) {
  // A --blender path that is not there is named as such.
  ExportOptions options;
  options.blender_path = "/nonexistent/blender";
  EXPECT_TRUE(FindBlender(options).empty());
  std::stringstream out;
  Status status = WriteFbx(testing::SmoothRandomBodyTake(3, 0.2, 1), options, out);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kOutput);
  EXPECT_EQ(status.error().message,
            "FBX export: --blender /nonexistent/blender is not an executable file (nor a program on PATH)");
  EXPECT_TRUE(out.str().empty());
  // No Blender anywhere: how to install it.
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  const char* env = std::getenv("VID2RIG_BLENDER");
  const std::string blender_env = env ? env : "";
  ::setenv("PATH", "/nonexistent", 1);
  ::unsetenv("VID2RIG_BLENDER");
  status = WriteFbx(testing::SmoothRandomBodyTake(3, 0.2, 1), ExportOptions{}, out);
  ::setenv("PATH", path.c_str(), 1);
  if (env) ::setenv("VID2RIG_BLENDER", blender_env.c_str(), 1);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kOutput);
  EXPECT_NE(status.error().message.find("apt-get install blender"), std::string::npos) << status.error().message;
  EXPECT_TRUE(out.str().empty());
}

// An output stream that takes `limit` bytes and then fails, as a file on a disk that fills up.
class FullDisk : public std::streambuf {
 public:
  explicit FullDisk(size_t limit) : limit_(limit) {}
  size_t written() const { return written_; }

 protected:
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    if (written_ >= limit_) return traits_type::eof();
    ++written_;
    return c;
  }
  std::streamsize xsputn(const char*, std::streamsize n) override {
    const auto taken = static_cast<std::streamsize>(std::min<size_t>(n, limit_ - written_));
    written_ += taken;
    return taken;
  }

 private:
  size_t limit_, written_ = 0;
};

TEST(Fbx, ADiskThatFillsUpIsAnErrorNotACutFile) {
  // A stand-in Blender that writes a 300 kB "FBX" to its last argument; the stream takes 100 kB of it.
  testing::ScratchFolder folder;
  const fs::path blender = folder / "blender";
  testing::WriteText(blender, "#!/bin/sh\nfor a; do last=$a; done\nhead -c 300000 /dev/zero > \"$last\"\n");
  fs::permissions(blender, fs::perms::owner_all);
  ExportOptions options;
  options.blender_path = blender.string();
  FullDisk disk(100'000);
  std::ostream out(&disk);
  const Status status = WriteFbx(testing::SmoothRandomBodyTake(3, 0.2, 1), options, out);
  ASSERT_FALSE(status) << "a cut FBX was reported as written";
  EXPECT_NE(status.error().message.find("disk full"), std::string::npos) << status.error().message;
  EXPECT_EQ(status.error().kind, ErrorKind::kOutput);
  EXPECT_EQ(disk.written(), 100'000u);
}

TEST(Fbx, BlenderThatFailsIsReported) {
  // /bin/false stands in for a Blender that crashes: the error says so and nothing is written.
  ExportOptions options;
  options.blender_path = "/bin/false";
  std::stringstream out;
  const Status status = WriteFbx(testing::SmoothRandomBodyTake(3, 0.2, 1), options, out);
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().message.find("Blender failed"), std::string::npos);
  EXPECT_TRUE(out.str().empty());
}

}  // namespace
}  // namespace vid2rig
