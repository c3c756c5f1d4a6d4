#include "exporters/fbx.h"

#include <cstring>
#include <filesystem>
#include <sstream>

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
  for (const std::string& broken : {original.substr(0, original.size() / 2), std::string("Kaydara FBX Binary  \0junk"),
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

TEST(Fbx, TheRegistryReadsFbxByExtension) {
  const ImporterEntry* importer = FindImporterByExtension(".FBX");
  ASSERT_NE(importer, nullptr);
  EXPECT_EQ(importer->read, &ReadFbx);
  EXPECT_FALSE(importer->file_units_unknown);  // the file says its units and axes
}

TEST(Fbx, MissingBlenderIsAClearOutputError) {
  ExportOptions options;
  options.blender_path = "/nonexistent/blender";
  EXPECT_TRUE(FindBlender(options).empty());
  std::stringstream out;
  const Status status = WriteFbx(testing::SmoothRandomBodyTake(3, 0.2, 1), options, out);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kOutput);
  EXPECT_NE(status.error().message.find("apt-get install blender"), std::string::npos);
  EXPECT_TRUE(out.str().empty());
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
