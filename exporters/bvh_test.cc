// exporters/bvh_test.cc — BVH writer/reader round trips, header contract, shared mocap files,
// validator defects, Assimp import and reader refusals.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "exporters/bvh.h"
#include "skeleton/body_model.h"
#include "skeleton/euler.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

// Smooth but large rotations (up to ~170°), and the left elbow passes through near-gimbal-lock poses
// (x = ±89.9° in ZXY).
Animation SmoothRandomAnimation(const Skeleton& skeleton, int frame_count, unsigned seed) {
  Animation animation = testing::TumblingAnimation(skeleton, frame_count, seed, 170, 29.97);
  const int joints = skeleton.JointCount();
  for (int f = 10; f < std::min(frame_count, 30); ++f) {
    const char axes[] = {'Z', 'X', 'Y'};
    const double degrees[] = {10.0 * f, f < 20 ? 89.9 : -89.9, 50.0 - 3.0 * f};
    animation.local_rotations[static_cast<size_t>(f) * joints + 5 % joints] = QuatFromEulerDegrees(axes, degrees);
  }
  return animation;
}

Take BodyTake(int frame_count) {
  Take take;
  take.skeleton = body::StandardSkeleton(1.75);
  take.animation = SmoothRandomAnimation(take.skeleton, frame_count, 7);
  take.subject_height_m = 1.75;
  return take;
}

std::string Written(const Take& take, const ExportOptions& options = {}) {
  std::ostringstream out;
  const Status status = WriteBvh(take, options, out);
  EXPECT_TRUE(status.has_value()) << status.error().message;
  return out.str();
}

Expected<Take> ReadText(const std::string& text) {
  std::istringstream in(text);
  return ReadBvh(in, ImportOptions{});
}

std::vector<std::string> Validated(const std::string& text) {
  std::istringstream in(text);
  return ValidateBvh(in);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

std::string Trimmed(const std::string& line) {
  const size_t first = line.find_first_not_of(" \t");
  return first == std::string::npos ? "" : line.substr(first);
}

int LineIndexOf(const std::vector<std::string>& lines, const std::string& prefix) {
  for (size_t i = 0; i < lines.size(); ++i) {
    if (Trimmed(lines[i]).starts_with(prefix)) return static_cast<int>(i);
  }
  return -1;
}

// Largest distance between any two rest joints: the tolerance scale for files in foreign units.
double FigureSize(const Skeleton& skeleton) {
  const std::vector<glm::vec3> rest = RestJointPositions(skeleton);
  glm::vec3 low = rest[0], high = rest[0];
  for (const glm::vec3& p : rest) {
    low = glm::min(low, p);
    high = glm::max(high, p);
  }
  return std::max(1e-6, static_cast<double>(glm::length(high - low)));
}

double MaxPositionError(const Take& a, const Take& b) {
  const std::vector<glm::vec3> pa = AllJointPositions(a.skeleton, a.animation);
  const std::vector<glm::vec3> pb = AllJointPositions(b.skeleton, b.animation);
  if (pa.size() != pb.size()) return INFINITY;
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, static_cast<double>(glm::length(pa[i] - pb[i])));
  return worst;
}

TEST(Bvh, BodyTakeRoundTripsThroughWriterAndReader) {
  const Take take = BodyTake(40);
  const auto read = ReadText(Written(take));
  ASSERT_TRUE(read.has_value()) << read.error().message;
  EXPECT_EQ(read->skeleton.names, take.skeleton.names);
  EXPECT_EQ(read->skeleton.parents, take.skeleton.parents);
  ASSERT_EQ(read->animation.frame_count, 40);
  EXPECT_NEAR(read->animation.fps, take.animation.fps, 1e-6);
  EXPECT_TRUE(read->animation.local_translations_m.empty());
  EXPECT_LT(MaxPositionError(take, *read), 1e-4);
  // Non-root offsets come back as written; the root's OFFSET is 0, its position in the channels.
  EXPECT_EQ(read->skeleton.rest_offsets_m[0], glm::vec3(0));
  for (int j = 1; j < take.skeleton.JointCount(); ++j) {
    EXPECT_LT(glm::length(read->skeleton.rest_offsets_m[j] - take.skeleton.rest_offsets_m[j]), 1e-6) << j;
  }
  for (int j = 0; j < take.skeleton.JointCount(); ++j) {
    ASSERT_EQ(read->skeleton.end_sites_m[j].has_value(), take.skeleton.end_sites_m[j].has_value()) << j;
    if (take.skeleton.end_sites_m[j]) {
      EXPECT_LT(glm::length(*read->skeleton.end_sites_m[j] - *take.skeleton.end_sites_m[j]), 1e-6) << j;
    }
  }
}

// iClone's 002_* root sits at x = -89.9795° in ZXY: within 0.03° of the lock, where an Euler
// decomposition that snaps to the lock loses ~3e-4 rad (0.6 mm per metre of figure).
TEST(Bvh, RotationsAHundredthOfADegreeFromGimbalLockRoundTrip) {
  Take take = BodyTake(6);
  const char axes[] = {'Z', 'X', 'Y'};
  const double x_deg[] = {89.98, -89.9795, 90.0007, -90.0, 89.999, -89.995};
  for (int f = 0; f < 6; ++f) {
    const double degrees[] = {30.0 + f, x_deg[f], -40.0 + 2 * f};
    take.animation.local_rotations[f * 16 + body::kAbdomen] = QuatFromEulerDegrees(axes, degrees);
  }
  const auto read = ReadText(Written(take));
  ASSERT_TRUE(read.has_value()) << read.error().message;
  EXPECT_LT(MaxPositionError(take, *read), 1e-4);
}

TEST(Bvh, WrittenEulerCurvesAreContinuous) {
  const std::vector<std::string> lines = Lines(Written(BodyTake(40)));
  const int first = LineIndexOf(lines, "Frame Time:") + 1;
  std::vector<double> previous;
  for (int f = 0; f < 40; ++f) {
    std::istringstream values(lines[first + f]);
    std::vector<double> current{std::istream_iterator<double>(values), std::istream_iterator<double>()};
    ASSERT_EQ(current.size(), 3u + 3u * 16u);
    for (size_t c = 3; c < current.size() && !previous.empty(); ++c) {
      // A 360° wrap would jump by > 300°; smooth motion plus gimbal passes stays well below that.
      EXPECT_LT(std::abs(current[c] - previous[c]), 180.0) << "frame " << f << " channel " << c;
    }
    previous = current;
  }
}

TEST(Bvh, HeaderFollowsTheContract) {
  const Take take = BodyTake(40);
  const std::vector<std::string> lines = Lines(Written(take));
  ASSERT_GT(lines.size(), 10u);
  EXPECT_EQ(lines[0], "HIERARCHY");
  EXPECT_EQ(lines[1], "ROOT Abdomen");
  EXPECT_EQ(lines[2], "{");
  EXPECT_EQ(lines[3], "\tOFFSET 0.000000 0.000000 0.000000");
  EXPECT_EQ(lines[4], "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation");
  int rotation_lines = 0, end_sites = 0;
  for (const std::string& line : lines) {
    const std::string t = Trimmed(line);
    if (t.starts_with("CHANNELS") && t != "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation") {
      EXPECT_EQ(t, "CHANNELS 3 Zrotation Xrotation Yrotation");
      ++rotation_lines;
    }
    if (t == "End Site") ++end_sites;
    if (t.find('{') != std::string::npos || t.find('}') != std::string::npos) {
      EXPECT_EQ(t.size(), 1u) << line;
    }
    if (t.starts_with("OFFSET")) {
      std::istringstream tokens(t);
      EXPECT_EQ(std::distance(std::istream_iterator<std::string>(tokens), std::istream_iterator<std::string>()), 4);
    }
  }
  EXPECT_EQ(rotation_lines, 15);
  EXPECT_EQ(end_sites, 5);
  const int motion = LineIndexOf(lines, "MOTION");
  ASSERT_GT(motion, 0);
  EXPECT_EQ(lines[motion + 1], "Frames: 40");
  ASSERT_TRUE(lines[motion + 2].starts_with("Frame Time: "));
  const double frame_time = std::stod(lines[motion + 2].substr(12));
  EXPECT_NEAR(frame_time, 1.0 / 29.97, 1e-9);
  // One line per frame and nothing after (the last getline line is the final frame).
  EXPECT_EQ(static_cast<int>(lines.size()) - (motion + 3), 40);
  EXPECT_EQ(Trimmed(lines[motion + 3]).find_first_not_of("0123456789.- "), std::string::npos);
}

TEST(Bvh, DecimalsOptionAndNoNegativeZero) {
  Take take = BodyTake(3);
  for (glm::quat& q : take.animation.local_rotations) q = glm::quat(1, 0, 0, 0);
  ExportOptions options;
  options.bvh_decimals = 3;
  const std::vector<std::string> lines = Lines(Written(take, options));
  const std::string& first_frame = lines[LineIndexOf(lines, "Frame Time:") + 1];
  EXPECT_TRUE(first_frame.ends_with(" 0.000 0.000 0.000")) << first_frame;
  EXPECT_EQ(first_frame.find("-0.000 "), std::string::npos) << first_frame;
  // Offsets too: a file read from another tool carries float dust such as -1e-9 (FBX through Assimp).
  take.skeleton.rest_offsets_m[1] = glm::vec3(-1e-9f, 0.1f, -0.0f);
  const std::string text = Written(take, options);
  EXPECT_NE(text.find("\tOFFSET 0.000000 0.100000 0.000000\n"), std::string::npos) << text.substr(0, 200);
  EXPECT_EQ(text.find("OFFSET -0.000000"), std::string::npos);
  EXPECT_EQ(text.find(" -0.000000"), std::string::npos);
  options.bvh_decimals = 0;
  std::ostringstream out;
  EXPECT_FALSE(WriteBvh(take, options, out).has_value());
}

Take GenericTake() {
  // root -> spine -> {upper arm, neck, tail}; "upper arm" has a space; no End Sites stored.
  Take take;
  Skeleton& s = take.skeleton;
  s.names = {"root", "spine", "upper arm", "neck", "tail"};
  s.parents = {-1, 0, 1, 1, 1};
  s.rest_offsets_m = {glm::vec3(0, 1, 0), glm::vec3(0, 0.4f, 0), glm::vec3(0.3f, 0, 0), glm::vec3(0, 0.2f, 0),
                      glm::vec3(0, -0.5f, -0.2f)};
  s.end_sites_m.resize(5);
  Animation& a = take.animation;
  a.fps = 24;
  a.frame_count = 30;
  for (int f = 0; f < a.frame_count; ++f) {
    a.root_translations_m.push_back(glm::vec3(0.01f * f, 1, -0.02f * f));
    for (int j = 0; j < 5; ++j) {
      a.local_rotations.push_back(glm::angleAxis(0.1f * f + j, glm::normalize(glm::vec3(1, j, 2))));
      // Bones stretch over time, so the translations cannot be folded into offsets.
      a.local_translations_m.push_back(s.rest_offsets_m[j] * (1.0f + 0.01f * f));
    }
  }
  return take;
}

TEST(Bvh, GenericSkeletonWithAnimatedTranslationsRoundTrips) {
  const Take take = GenericTake();
  const std::string text = Written(take);
  EXPECT_NE(text.find("\tJOINT upper_arm\n"), std::string::npos);
  const auto read = ReadText(text);
  ASSERT_TRUE(read.has_value()) << read.error().message;
  EXPECT_EQ(read->skeleton.names, (std::vector<std::string>{"root", "spine", "upper_arm", "neck", "tail"}));
  EXPECT_EQ(read->skeleton.parents, take.skeleton.parents);
  EXPECT_EQ(read->animation.local_translations_m.size(), take.animation.local_translations_m.size());
  EXPECT_NEAR(read->animation.fps, 24.0, 1e-6);
  EXPECT_LT(MaxPositionError(take, *read), 1e-4);
  // Leaves got End Sites a quarter of their incoming bone long, along it.
  for (int j : {2, 3, 4}) {
    ASSERT_TRUE(read->skeleton.end_sites_m[j].has_value()) << j;
    EXPECT_LT(glm::length(*read->skeleton.end_sites_m[j] - 0.25f * take.skeleton.rest_offsets_m[j]), 1e-6) << j;
  }
  EXPECT_FALSE(read->skeleton.end_sites_m[1].has_value());
  EXPECT_TRUE(Validated(text).empty());
}

TEST(Bvh, ConstantJointPositionChannelsFoldIntoOffsets) {
  const std::string text =
      "HIERARCHY\r\nROOT Hips\r\n{\r\n\tOFFSET 0 0 0\r\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation "
      "Xrotation Yrotation\r\n\tJOINT Spine\r\n\t{\r\n\t\tOFFSET 9 9 9\r\n\t\tCHANNELS 6 Xposition Yposition "
      "Zposition Zrotation Xrotation Yrotation\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 5 0\r\n\t\t}\r\n\t}\r\n"
      "}\r\nMOTION\r\nFrames:\t2\r\nFrame Time:\t0.0333333\r\n"
      "1 2 3 0 0 0 0 10 0 90 0 0\r\n1 2 4 0 0 0 0 10 0 0 0 0\r\n\r\n";
  const auto read = ReadText(text);
  ASSERT_TRUE(read.has_value()) << read.error().message;
  EXPECT_TRUE(read->animation.local_translations_m.empty());
  EXPECT_EQ(read->skeleton.rest_offsets_m[1], glm::vec3(0, 10, 0));  // channels replace the OFFSET
  EXPECT_EQ(read->animation.root_translations_m[1], glm::vec3(1, 2, 4));
  const std::vector<glm::vec3> p = AllJointPositions(read->skeleton, read->animation);
  EXPECT_LT(glm::length(p[1] - glm::vec3(1, 12, 3)), 1e-5);
  EXPECT_TRUE(Validated(text).empty());
}

std::vector<std::filesystem::path> SharedMocapFiles() {
  std::vector<std::filesystem::path> files;
  const std::filesystem::path dir = VID2RIG_SHARED_DIR "/data/mocap";
  if (!std::filesystem::is_directory(dir)) return files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() == ".bvh") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string FileText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int DeclaredFrames(const std::string& text) {
  const size_t at = text.find("Frames:");
  return at == std::string::npos ? -1 : std::stoi(text.substr(at + 7));
}

TEST(Bvh, SharedMocapFilesReadAndRoundTrip) {
  const auto files = SharedMocapFiles();
  if (files.empty()) GTEST_SKIP() << "../shared absent: no " VID2RIG_SHARED_DIR "/data/mocap/*.bvh";
  for (const auto& path : files) {
    SCOPED_TRACE(path.filename().string());
    const std::string text = FileText(path);
    const auto read = ReadText(text);
    ASSERT_TRUE(read.has_value()) << read.error().message;
    EXPECT_EQ(read->animation.frame_count, DeclaredFrames(text));
    EXPECT_GT(read->skeleton.JointCount(), 15);
    for (const glm::vec3& p : AllJointPositions(read->skeleton, read->animation)) {
      ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
    }
    EXPECT_TRUE(Validated(text).empty()) << Validated(text)[0];

    const std::string rewritten = Written(*read);
    EXPECT_TRUE(Validated(rewritten).empty());
    const auto reread = ReadText(rewritten);
    ASSERT_TRUE(reread.has_value()) << reread.error().message;
    EXPECT_EQ(reread->skeleton.parents, read->skeleton.parents);
    EXPECT_NEAR(reread->animation.fps, read->animation.fps, 1e-6);
    EXPECT_LT(MaxPositionError(*read, *reread), 1e-4 * FigureSize(read->skeleton));
  }
}

TEST(Bvh, ValidatorIsCleanOnOwnOutput) {
  EXPECT_TRUE(Validated(Written(BodyTake(40))).empty());
}

// Broken copies of a good file: each must give a defect that names the problem, and the reader
// must refuse it too.
TEST(Bvh, ValidatorAndReaderCatchBrokenCopies) {
  const std::vector<std::string> good = Lines(Written(BodyTake(20)));
  const int motion = LineIndexOf(good, "MOTION");
  const int first_frame = motion + 3;
  struct Case {
    std::string name, expected_word;
    std::vector<std::string> lines;
  };
  std::vector<Case> cases;
  {
    auto lines = good;
    lines[first_frame + 5].erase(lines[first_frame + 5].rfind(' '));
    cases.push_back({"value deleted", "50 values, expected 51", lines});
  }
  {
    auto lines = good;
    lines[motion + 1] = "Frames: 25";
    cases.push_back({"Frames too big", "Frames: 25", lines});
  }
  {
    auto lines = good;
    lines[first_frame + 7] = lines[first_frame + 7].substr(0, lines[first_frame + 7].rfind(' ')) + " nan";
    cases.push_back({"nan value", "non-finite", lines});
  }
  {
    auto lines = good;
    const int channels = LineIndexOf(lines, "CHANNELS 3");
    lines[channels] = "\t\tCHANNELS 4 Zrotation Xrotation Yrotation";
    cases.push_back({"CHANNELS count", "CHANNELS 4", lines});
  }
  {
    auto lines = good;
    lines.erase(lines.begin() + motion - 1);  // the root's closing brace
    cases.push_back({"missing brace", "brace", lines});
  }
  {
    auto lines = good;
    lines[motion + 2] = "Frame Time: 0";
    cases.push_back({"Frame Time 0", "Frame Time", lines});
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::vector<std::string> defects = Validated(Joined(c.lines));
    ASSERT_FALSE(defects.empty());
    bool named = false;
    for (const std::string& d : defects) named |= d.find(c.expected_word) != std::string::npos;
    EXPECT_TRUE(named) << defects[0];
    const auto read = ReadText(Joined(c.lines));
    ASSERT_FALSE(read.has_value());
    EXPECT_EQ(read.error().kind, ErrorKind::kInput);
    EXPECT_EQ(read.error().message.find('\n'), std::string::npos);
  }
  // Several defects at once are all reported.
  auto lines = good;
  lines[motion + 2] = "Frame Time: -1";
  lines[first_frame + 1] += " 1";
  lines[first_frame + 2] += " x";
  EXPECT_GE(Validated(Joined(lines)).size(), 3u);
  // The reader's message names the line.
  lines = good;
  lines[first_frame + 5].erase(lines[first_frame + 5].rfind(' '));
  const auto read = ReadText(Joined(lines));
  ASSERT_FALSE(read.has_value());
  EXPECT_EQ(read.error().message, fmt::format("line {}: expected 51 values, found 50", first_frame + 6));
}

TEST(Bvh, AssimpImportsOurBodyFile) {
  const Take take = BodyTake(40);
  const std::string text = Written(take);
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFileFromMemory(text.data(), text.size(), 0, "bvh");
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_EQ(scene->mNumAnimations, 1u);
  const aiAnimation* animation = scene->mAnimations[0];
  ASSERT_EQ(animation->mNumChannels, 16u);
  for (unsigned c = 0; c < animation->mNumChannels; ++c) {
    EXPECT_EQ(animation->mChannels[c]->mNumRotationKeys, 40u) << animation->mChannels[c]->mNodeName.C_Str();
  }
  for (const std::string& name : take.skeleton.names) {
    EXPECT_NE(scene->mRootNode->FindNode(name.c_str()), nullptr) << name;
  }
}

TEST(Bvh, ReaderRefusesBrokenFilesWithoutCrashing) {
  const std::string good = Written(BodyTake(10));
  const std::string hierarchy_end = "}\nMOTION";
  const size_t motion = good.find(hierarchy_end);
  ASSERT_NE(motion, std::string::npos);
  const std::string second_root =
      good.substr(0, motion + 2) + "ROOT Other\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Zrotation Xrotation Yrotation\n}\n" +
      good.substr(motion + 2);
  std::string garbage(2000, '\0');
  std::mt19937 random(3);
  for (char& c : garbage) c = static_cast<char>(random());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"truncated", good.substr(0, good.size() / 2)},
      {"truncated in hierarchy", good.substr(0, 300)},
      {"second ROOT", second_root},
      {"garbage", garbage},
      {"empty", ""},
      {"huge Frames", good.substr(0, good.find("Frames:")) + "Frames: 2000000000\nFrame Time: 0.1\n1 2 3\n"},
  };
  for (const auto& [name, text] : cases) {
    const auto read = ReadText(text);
    ASSERT_FALSE(read.has_value()) << name;
    EXPECT_EQ(read.error().kind, ErrorKind::kInput) << name;
    EXPECT_FALSE(Validated(text).empty()) << name;
  }
  EXPECT_NE(ReadText(second_root).error().message.find("second ROOT"), std::string::npos);
  // Random single-byte mutations: any result is fine as long as nothing crashes.
  const std::string small = Written(BodyTake(2));
  for (int i = 0; i < 3000; ++i) {
    std::string mutated = small;
    const size_t at = random() % mutated.size();
    switch (random() % 3) {
      case 0: mutated[at] = static_cast<char>(random()); break;
      case 1: mutated.erase(at, 1 + random() % 20); break;
      default: mutated.insert(at, std::string(1 + random() % 3, "{} \n0-.eJ"[random() % 9]));
    }
    const auto read = ReadText(mutated);
    if (read) {
      EXPECT_TRUE(read->Validate().has_value());
    }
    Validated(mutated);
  }
}

// A chain of `joints` joints, all named `name`, one channel-less frame header with `frames` frames.
std::string ChainText(int joints, const std::string& name, const std::string& frames) {
  std::string text = "HIERARCHY\nROOT " + name + "\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int j = 1; j < joints; ++j) text += "JOINT " + name + "\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n";
  for (int j = 0; j < joints; ++j) text += "}\n";
  return text + "MOTION\nFrames: " + frames + "\nFrame Time: 0.5\n";
}

TEST(Bvh, ReaderLimitsAndNames) {
  const auto too_many = ReadText(ChainText(10'001, "J", "0"));
  ASSERT_FALSE(too_many.has_value());
  EXPECT_NE(too_many.error().message.find("more than 10000 joints"), std::string::npos) << too_many.error().message;
  EXPECT_FALSE(Validated(ChainText(10'001, "J", "0")).empty());

  const auto too_long = ReadText(ChainText(100, "J", "200000"));
  ASSERT_FALSE(too_long.has_value());
  EXPECT_NE(too_long.error().message.find("10000000 values"), std::string::npos) << too_long.error().message;

  // 10,000 joints of one name: unique names, deep nesting, no stack overflow, and fast.
  const auto deep = ReadText(ChainText(10'000, "Bone", "0"));
  ASSERT_TRUE(deep.has_value()) << deep.error().message;
  EXPECT_EQ(deep->skeleton.names[1], "Bone_2");
  EXPECT_EQ(deep->skeleton.parents[9'999], 9'998);
  // (Not written back: tab indentation makes a 10,000-deep chain a 200 MB file.)

  const auto spaced = ReadText(
      "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nJOINT Left Hand\n{\nOFFSET 1 0 0\n"
      "CHANNELS 3 ZROTATION XROTATION YROTATION\n}\n}\nMOTION\nFrames: 1\nFrame Time: .5\n0 0 0 0 0 90\n");
  ASSERT_TRUE(spaced.has_value()) << spaced.error().message;
  EXPECT_EQ(spaced->skeleton.names[1], "Left_Hand");
  EXPECT_FALSE(spaced->skeleton.end_sites_m[1].has_value());
  EXPECT_NEAR(spaced->animation.fps, 2.0, 1e-12);
}

// A long take of a deep rig writes and reads back whole (its speed is a benchmark matter, not a test's).
TEST(Bvh, LargeTakeRoundTrips) {
  Take take;
  Skeleton& s = take.skeleton;
  for (int j = 0; j < 100; ++j) {
    s.names.push_back(fmt::format("j{}", j));
    s.parents.push_back(static_cast<int16_t>(j - 1));
    s.rest_offsets_m.push_back(glm::vec3(0, 0.05f, 0));
  }
  s.end_sites_m.resize(100);
  take.animation = SmoothRandomAnimation(s, 5000, 11);
  const std::string text = Written(take);
  EXPECT_GT(text.size(), 5000u * 300u * 8u);
  const auto read = ReadText(text);
  ASSERT_TRUE(read.has_value()) << read.error().message;
  EXPECT_EQ(read->animation.frame_count, 5000);
}

}  // namespace
}  // namespace vid2rig
