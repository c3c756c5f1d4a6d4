#include "converter/lift.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "converter/smoothing.h"
#include "skeleton/anthropometry.h"

namespace vid2rig {
namespace {

constexpr double kHeight = 1.75;
constexpr double kPixelsPerMetre = 200;
constexpr double kFps = 30;  // of the test sequences
const cv::Point2f kImageOrigin(320, 460);  // image point of world (0, 0)

glm::quat AxisAngle(double degrees, glm::vec3 axis) {
  return glm::angleAxis(static_cast<float>(glm::radians(degrees)), axis);
}

bool IsDescendant(int joint, int ancestor) {
  for (int j = body::kParents[joint]; j >= 0; j = body::kParents[j]) {
    if (j == ancestor) return true;
  }
  return false;
}

// Turns everything below `joint` about the joint's position.
void RotateBelow(Pose3D* pose, int joint, const glm::quat& rotation) {
  for (int j = 0; j < body::kJointCount; ++j) {
    if (IsDescendant(j, joint)) (*pose)[j] = (*pose)[joint] + rotation * ((*pose)[j] - (*pose)[joint]);
  }
}

Pose3D RestPose() { return body::StandardRestPositions(kHeight); }

// Orthographic camera: u = s x + c, v = -s y + c.
Pose2D Project(const Pose3D& pose, std::mt19937* rng = nullptr, double noise_px = 0) {
  std::normal_distribution<float> noise(0, static_cast<float>(noise_px));
  Pose2D image;
  for (int j = 0; j < body::kJointCount; ++j) {
    const float du = rng ? noise(*rng) : 0, dv = rng ? noise(*rng) : 0;
    image.joint_in_image_px[j] = cv::Point2f(kImageOrigin.x + kPixelsPerMetre * pose[j].x + du,
                                             kImageOrigin.y - kPixelsPerMetre * pose[j].y + dv);
    image.confidence[j] = 1;
  }
  return image;
}

// The scale of the rest body, with the world origin where the truth has it.
BodyScale TruthScale() {
  const Pose3D rest = RestPose();
  BodyScale scale;
  scale.pixels_per_metre = kPixelsPerMetre;
  scale.origin_u_px = kImageOrigin.x;
  scale.floor_v_px = kImageOrigin.y;
  for (int j = 1; j < body::kJointCount; ++j) scale.bone_length_m[j] = glm::distance(rest[j], rest[body::kParents[j]]);
  return scale;
}

// Truth relative to its abdomen in z (the lift puts the abdomen at z = 0).
glm::vec3 TruthRelative(const Pose3D& truth, int joint) {
  return truth[joint] - glm::vec3(0, 0, truth[body::kAbdomen].z);
}

// Options for exact (or nearly exact) 2D: no margin for tracking noise, so the geometry is tested exactly.
LiftOptions ExactImage() {
  LiftOptions options;
  options.limb_noise_margin_m = 0;
  return options;
}

Pose3D LiftOne(const Pose3D& truth, Facing facing = Facing::kFront) {
  auto lifted = LiftSequence({Project(truth)}, kFps, TruthScale(), facing, ExactImage());
  EXPECT_TRUE(lifted.has_value());
  return lifted->front();
}

TEST(Lift, RecoversDepthOfATiltedForearm) {
  Pose3D truth = RestPose();
  RotateBelow(&truth, body::kLeftElbow, AxisAngle(-40, {0, 1, 0}));  // forearm toward the camera (+Z)
  ASSERT_GT(truth[body::kLeftWrist].z, 0.1f);
  const Pose3D lifted = LiftOne(truth);
  EXPECT_NEAR(lifted[body::kLeftWrist].z, truth[body::kLeftWrist].z, 1e-3);
  for (int j = 0; j < body::kJointCount; ++j) {
    for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(lifted[j][axis], TruthRelative(truth, j)[axis], 1e-3) << j;
  }
}

TEST(Lift, BentKneePutsTheAnkleBehindAndBentElbowPutsTheWristInFront) {
  Pose3D truth = RestPose();
  RotateBelow(&truth, body::kLeftKnee, AxisAngle(60, {1, 0, 0}));  // shank backward (-Z)
  RotateBelow(&truth, body::kRightShoulder, AxisAngle(90, {0, 0, 1}));  // right arm hanging down
  RotateBelow(&truth, body::kRightElbow, AxisAngle(-90, {1, 0, 0}));  // forearm forward (+Z)
  ASSERT_LT(truth[body::kLeftAnkle].z, -0.1f);
  ASSERT_GT(truth[body::kRightWrist].z, 0.1f);
  const Pose3D lifted = LiftOne(truth);
  EXPECT_LT(lifted[body::kLeftAnkle].z, lifted[body::kLeftKnee].z - 0.1f);
  EXPECT_NEAR(lifted[body::kLeftAnkle].z, truth[body::kLeftAnkle].z, 1e-3);
  EXPECT_GT(lifted[body::kRightWrist].z, lifted[body::kRightElbow].z + 0.1f);
  EXPECT_NEAR(lifted[body::kRightWrist].z, truth[body::kRightWrist].z, 1e-3);
}

// A straight arm raised 50 degrees forward looks the same as one 50 degrees back, and no limit tells the two
// apart: the lift gives it no depth rather than a guess that is wrong half the time (twice the error of
// none). Raised 80 degrees, the other reading is 80 degrees of shoulder extension, past its 60-degree limit,
// so the sign is decided and the depth comes back.
TEST(Lift, AnUndecidedSignGivesNoDepthAndALimitDecidesIt) {
  const auto arm_raised = [](double degrees) {
    Pose3D pose = RestPose();
    RotateBelow(&pose, body::kLeftShoulder, AxisAngle(-degrees, {1, 0, 0}) * AxisAngle(-90, {0, 0, 1}));
    return pose;
  };
  const Pose3D ambiguous = arm_raised(50);
  ASSERT_GT(ambiguous[body::kLeftWrist].z, 0.3f);
  auto lifted = LiftSequence(std::vector<Pose2D>(10, Project(ambiguous)), kFps, TruthScale(), Facing::kFront, ExactImage());
  ASSERT_TRUE(lifted.has_value());
  for (const Pose3D& pose : *lifted) {
    EXPECT_NEAR(pose[body::kLeftElbow].z, pose[body::kLeftShoulder].z, 1e-6);
    EXPECT_NEAR(pose[body::kLeftWrist].z, pose[body::kLeftShoulder].z, 1e-6);
  }
  // undecided_sign_scale = 1 keeps the guess (the paper's behaviour, with our sign choice).
  LiftOptions guess = ExactImage();
  guess.undecided_sign_scale = 1;
  auto guessed = LiftSequence(std::vector<Pose2D>(10, Project(ambiguous)), kFps, TruthScale(), Facing::kFront, guess);
  ASSERT_TRUE(guessed.has_value());
  EXPECT_GT(std::abs(guessed->front()[body::kLeftElbow].z - guessed->front()[body::kLeftShoulder].z), 0.15f);

  const Pose3D decided_truth = arm_raised(80);
  auto decided = LiftSequence(std::vector<Pose2D>(10, Project(decided_truth)), kFps, TruthScale(), Facing::kFront, ExactImage());
  ASSERT_TRUE(decided.has_value());
  for (int j : {body::kLeftElbow, body::kLeftWrist}) {
    EXPECT_NEAR(decided->front()[j].z, TruthRelative(decided_truth, j).z, 1e-3) << j;
  }
}

// The sign solver keeps its backward costs only every few dozen frames and recomputes the rest (memory);
// what decides a sign at the end of a long clip must still reach its first frame. The arm is raised 50
// degrees (undecided, as above) for 180 frames, then 80 (decided: forward) for the last 20; its |dz|
// never nears 0, so it cannot flip, and every frame gets the forward reading. The first 180 frames alone
// stay undecided.
TEST(Lift, ASignDecidedAtTheEndOfALongClipHoldsFromItsStart) {
  const auto arm_raised = [](double degrees) {
    Pose3D pose = RestPose();
    RotateBelow(&pose, body::kLeftShoulder, AxisAngle(-degrees, {1, 0, 0}) * AxisAngle(-90, {0, 0, 1}));
    return pose;
  };
  std::vector<Pose3D> truth;
  for (int f = 0; f < 200; ++f) truth.push_back(arm_raised(f < 180 ? 50 : 50 + 30.0 * (f - 180) / 19));
  std::vector<Pose2D> image;
  for (const Pose3D& pose : truth) image.push_back(Project(pose));
  auto lifted = LiftSequence(image, kFps, TruthScale(), Facing::kFront, ExactImage());
  ASSERT_TRUE(lifted.has_value());
  for (size_t f = 0; f < truth.size(); ++f) {
    for (int j : {body::kLeftElbow, body::kLeftWrist}) {
      EXPECT_NEAR((*lifted)[f][j].z, TruthRelative(truth[f], j).z, 1e-3) << "frame " << f << " joint " << j;
    }
  }
  image.resize(180);
  auto undecided = LiftSequence(image, kFps, TruthScale(), Facing::kFront, ExactImage());
  ASSERT_TRUE(undecided.has_value());
  EXPECT_NEAR(undecided->front()[body::kLeftWrist].z, undecided->front()[body::kLeftShoulder].z, 1e-6);
}

// No joint limit decides a trunk's lean (the hips turn both ways), but balance does: bent 50 degrees
// toward the camera, the mirror reading leans about 47 degrees back (after the deadband), which a standing
// person cannot.
TEST(Lift, ATrunkBentFarForwardIsNotReadAsLeaningBack) {
  Pose3D truth = RestPose();
  const glm::quat bend = AxisAngle(50, {1, 0, 0});  // the chest toward +Z, the camera
  const glm::vec3 abdomen = truth[body::kAbdomen];
  for (int j = 0; j < body::kJointCount; ++j) {
    if (j == body::kChest || IsDescendant(j, body::kChest)) truth[j] = abdomen + bend * (truth[j] - abdomen);
  }
  const float neck_z = TruthRelative(truth, body::kNeck).z;
  ASSERT_GT(neck_z, 0.3f);
  const std::vector<Pose2D> image(10, Project(truth));
  auto lifted = LiftSequence(image, kFps, TruthScale(), Facing::kFront, ExactImage());
  ASSERT_TRUE(lifted.has_value());
  // The torso deadband reads 10 % of the foreshortening as none: 0.70 of the bone's length in depth
  // instead of sin 50 = 0.77.
  EXPECT_GT(lifted->front()[body::kNeck].z, 0.85f * neck_z);
  EXPECT_LT(lifted->front()[body::kNeck].z, 1.02f * neck_z);
  // Without the balance limit nothing decides the sign, and an undecided sign gets no depth.
  LiftOptions no_limit = ExactImage();
  no_limit.max_back_lean_deg = 180;
  auto undecided = LiftSequence(image, kFps, TruthScale(), Facing::kFront, no_limit);
  ASSERT_TRUE(undecided.has_value());
  EXPECT_NEAR(undecided->front()[body::kNeck].z, 0.0f, 1e-6);
  // Upside down (a handstand), balance says nothing: the limit is off and the sign stays undecided.
  Pose3D inverted = truth;
  for (glm::vec3& q : inverted) q = abdomen + AxisAngle(180, {0, 0, 1}) * (q - abdomen);
  auto handstand = LiftSequence(std::vector<Pose2D>(10, Project(inverted)), kFps, TruthScale(), Facing::kFront, ExactImage());
  ASSERT_TRUE(handstand.has_value());
  EXPECT_NEAR(handstand->front()[body::kNeck].z, 0.0f, 1e-6);
}

TEST(Lift, FacingAwayTurnsForward) {
  Pose3D truth = RestPose();
  RotateBelow(&truth, body::kLeftKnee, AxisAngle(60, {1, 0, 0}));
  RotateBelow(&truth, body::kRightKnee, AxisAngle(30, {1, 0, 0}));
  // The same body turned to face -Z: x -> -x, z -> -z, so its knees now bend toward the camera.
  for (glm::vec3& p : truth) p = glm::vec3(-p.x, p.y, -p.z);
  const Pose3D lifted = LiftOne(truth, Facing::kBack);
  EXPECT_GT(lifted[body::kLeftAnkle].z, lifted[body::kLeftKnee].z + 0.1f);
  EXPECT_NEAR(lifted[body::kLeftAnkle].z, truth[body::kLeftAnkle].z, 1e-3);
  EXPECT_NEAR(lifted[body::kRightAnkle].z, truth[body::kRightAnkle].z, 1e-3);
}

TEST(Lift, BoneLongerThanItsLengthGivesZeroDepthAndAFlag) {
  const Pose3D truth = RestPose();
  BodyScale scale = TruthScale();
  scale.bone_length_m[body::kLeftWrist] *= 0.95;  // the image forearm is now 5 % too long
  auto result = LiftSequenceDetailed({Project(truth)}, kFps, scale, Facing::kFront, {});
  ASSERT_TRUE(result.has_value());
  EXPECT_TRUE(result->clamped[0][body::kLeftWrist]);
  EXPECT_FALSE(result->clamped[0][body::kRightWrist]);
  EXPECT_EQ(result->abs_dz_m[0][body::kLeftWrist], 0);
  const Pose3D& lifted = result->poses[0];
  EXPECT_FALSE(std::isnan(lifted[body::kLeftWrist].z));
  EXPECT_NEAR(lifted[body::kLeftWrist].z, lifted[body::kLeftElbow].z, 1e-6);
}

TEST(Lift, RejectsABadScaleOrFrameRate) {
  BodyScale scale = TruthScale();
  scale.pixels_per_metre = 0;
  EXPECT_FALSE(LiftSequence({Project(RestPose())}, kFps, scale, Facing::kFront, {}).has_value());
  const auto no_rate = LiftSequence({Project(RestPose())}, 0, TruthScale(), Facing::kFront, {});
  ASSERT_FALSE(no_rate.has_value());
  EXPECT_NE(no_rate.error().message.find("frame rate"), std::string::npos) << no_rate.error().message;
}

// A straight-ish left arm swinging forward and back through the image plane (walking), while the right
// forearm stays near the image plane (noisy |dz|) and then flexes forward; 0.5 px image noise.
std::vector<Pose3D> SwingSequence(int frames) {
  std::vector<Pose3D> truth;
  for (int f = 0; f < frames; ++f) {
    const double swing = 35 * std::sin(2 * M_PI * f / 30.0);
    Pose3D pose = RestPose();
    RotateBelow(&pose, body::kLeftShoulder, AxisAngle(-swing, {1, 0, 0}) * AxisAngle(-90, {0, 0, 1}));
    RotateBelow(&pose, body::kLeftElbow, AxisAngle(-20, {1, 0, 0}));  // elbow a little bent, forward
    RotateBelow(&pose, body::kRightShoulder, AxisAngle(90, {0, 0, 1}));
    const double flexion = f < frames / 2 ? 0 : 80.0 * (f - frames / 2) / (frames / 2);
    RotateBelow(&pose, body::kRightElbow, AxisAngle(-flexion, {1, 0, 0}));
    truth.push_back(pose);
  }
  return truth;
}

TEST(Lift, SignsFollowASwingThroughTheImagePlaneAndIgnoreNoiseNearIt) {
  const std::vector<Pose3D> truth = SwingSequence(60);
  std::mt19937 rng(7);
  std::vector<Pose2D> image;
  for (const Pose3D& pose : truth) image.push_back(Project(pose, &rng, 0.5));
  // As in the pipeline: 2D trajectories are smoothed before the lift, since |dz| amplifies noise near d = L.
  SmoothPoses2D(&image, 30, {});
  const LiftOptions options = ExactImage();
  auto result = LiftSequenceDetailed(image, kFps, TruthScale(), Facing::kFront, options);
  ASSERT_TRUE(result.has_value());
  int checked = 0, wrong = 0;
  for (size_t f = 0; f < truth.size(); ++f) {
    const Pose3D& lifted = result->poses[f];
    EXPECT_EQ(lifted[body::kAbdomen].z, 0);
    for (int j : {body::kLeftElbow, body::kLeftWrist, body::kRightWrist}) {
      const double true_dz = truth[f][j].z - truth[f][body::kParents[j]].z;
      const double lifted_dz = lifted[j].z - lifted[body::kParents[j]].z;
      // Near the image plane 0.5 px of noise is worth up to ~5 cm of |dz| per bone (d/dd sqrt(L^2 - d^2)).
      EXPECT_NEAR(lifted[j].z, TruthRelative(truth[f], j).z, 0.12) << "frame " << f << " joint " << j;
      if (std::abs(true_dz) < 0.06) continue;
      ++checked;
      if (true_dz * lifted_dz < 0) ++wrong;
    }
  }
  EXPECT_GT(checked, 60);
  EXPECT_EQ(wrong, 0);
}

TEST(Lift, EstimatesScaleAndBonesRobustly) {
  Pose3D rest = RestPose();
  std::vector<Pose2D> image(40, Project(rest));
  Pose3D bent = rest;
  RotateBelow(&bent, body::kLeftElbow, AxisAngle(-60, {0, 1, 0}));
  image[0] = Project(bent);  // the first frame's forearm is foreshortened: later frames raise it
  Pose2D outlier = Project(rest);
  outlier.joint_in_image_px[body::kRightAnkle].y += 40;  // one bad frame must not inflate the shank
  image[20] = outlier;
  const BodyScale scale = EstimateBodyScale(image, kHeight, 0);
  EXPECT_NEAR(scale.pixels_per_metre, kPixelsPerMetre, 0.5);
  EXPECT_NEAR(scale.floor_v_px, kImageOrigin.y, 0.5);
  EXPECT_NEAR(scale.origin_u_px, kImageOrigin.x, 1e-3);
  const BodyScale truth = TruthScale();
  for (int j = 1; j < body::kJointCount; ++j) EXPECT_NEAR(scale.bone_length_m[j], truth.bone_length_m[j], 5e-3) << j;
}

// The same body scaled about its abdomen (a subject walking toward a perspective camera grows in the image).
Pose3D ScaledAboutTheAbdomen(Pose3D pose, float factor) {
  for (glm::vec3& p : pose) p = pose[body::kAbdomen] + factor * (p - pose[body::kAbdomen]);
  return pose;
}

// A subject who grows 30 % in the image over two seconds keeps its size: each frame's body is measured at
// its own scale, not the first frame's (which made it 30 % too big and clamped every bone's depth to 0).
// A torso leaning 40 degrees forward shrinks its image height but is no change of scale: the legs say so.
TEST(Lift, ASubjectGrowingInTheImageKeepsItsSizeAndALeanIsNoChangeOfScale) {
  const Pose3D rest = RestPose();
  const int frames = 60;
  std::vector<Pose2D> growing, leaning;
  for (int t = 0; t < frames; ++t) {
    growing.push_back(Project(ScaledAboutTheAbdomen(rest, 1 + 0.3f * t / (frames - 1))));
    Pose3D lean = rest;
    RotateBelow(&lean, body::kAbdomen, AxisAngle(-40.0 * std::min(1.0, t / 20.0), {1, 0, 0}));
    for (int j : {body::kLeftHip, body::kRightHip, body::kLeftKnee, body::kRightKnee, body::kLeftAnkle,
                  body::kRightAnkle}) {
      lean[j] = rest[j];  // the lean is above the hips
    }
    leaning.push_back(Project(lean));
  }
  const auto torso_height_m = [](const Pose3D& p) {
    return glm::distance(p[body::kNeck], 0.5f * (p[body::kLeftHip] + p[body::kRightHip]));
  };
  const auto shoulder_width_m = [](const Pose3D& p) { return glm::distance(p[body::kLeftShoulder], p[body::kRightShoulder]); };
  const auto thigh_m = [](const Pose3D& p) { return glm::distance(p[body::kLeftHip], p[body::kLeftKnee]); };

  const BodyScale grown = EstimateBodyScale(growing, kHeight, 0);
  ASSERT_EQ(grown.scale_over_first.size(), size_t(frames));
  // The documented deadband: a real change comes out 5 % short (mid-clip, where the window is centred; the
  // reference, a median over the first 6 frames of this steady growth, takes another 1.5 % off).
  const int mid = 45;
  const double true_mid = 1 + 0.3 * mid / (frames - 1);
  EXPECT_NEAR(grown.scale_over_first[mid], true_mid - 0.05, 0.025);
  EXPECT_NEAR(grown.scale_over_first.back(), 1.3 - 0.05, 0.04);  // the ends lag a little more
  const auto lifted = LiftSequence(growing, kFps, grown, Facing::kFront, ExactImage());
  ASSERT_TRUE(lifted.has_value());
  for (int t : {mid, frames - 1}) {
    EXPECT_NEAR(torso_height_m((*lifted)[t]) / torso_height_m(rest), 1, 0.07) << "frame " << t;
    EXPECT_NEAR(shoulder_width_m((*lifted)[t]) / shoulder_width_m(rest), 1, 0.07) << "frame " << t;
  }
  // Tracking noise (2 px) moves it little; a later first frame is the reference (its ratio is 1).
  std::mt19937 rng(3);
  std::vector<Pose2D> noisy;
  for (int t = 0; t < frames; ++t) noisy.push_back(Project(ScaledAboutTheAbdomen(rest, 1 + 0.3f * t / (frames - 1)), &rng, 2));
  const BodyScale from_noisy = EstimateBodyScale(noisy, kHeight, 5);

  EXPECT_EQ(from_noisy.scale_over_first[5], 1.0);
  EXPECT_NEAR(from_noisy.scale_over_first[mid], true_mid / (1 + 0.3 * 5 / (frames - 1)) - 0.05, 0.02);
  // A per-frame scale that does not fit the clip is refused.
  BodyScale short_scale = grown;
  short_scale.scale_over_first.pop_back();
  EXPECT_FALSE(LiftSequence(growing, kFps, short_scale, Facing::kFront, ExactImage()).has_value());

  const BodyScale leant = EstimateBodyScale(leaning, kHeight, 0);
  for (int t = 0; t < frames; ++t) EXPECT_NEAR(leant.scale_over_first[t], 1, 1e-6) << "frame " << t;
  const auto lean_lifted = LiftSequence(leaning, kFps, leant, Facing::kFront, ExactImage());
  ASSERT_TRUE(lean_lifted.has_value());
  EXPECT_NEAR(thigh_m(lean_lifted->back()), thigh_m(rest), 1e-3);
}

// Tracked limb joints drift by centimetres, and near d = s L that is a large false |dz|: a standing body
// whose knees and wrist drift up to 2 cm would get legs and arms swung 10+ cm out of the image plane. The
// noise margin keeps them in it, and a really foreshortened forearm (60 degrees toward the camera) still
// gets more than half of its depth (60 % at the default 9 cm); the price is that bones within ~37-50
// degrees of the image plane get none.
TEST(Lift, TrackingNoiseNearTheImagePlaneGivesNoFalseDepth) {
  // Slow drift, as tracked joints have it: up to 2 cm, each joint on its own 40-frame cycle.
  Pose3D tilted = RestPose();
  RotateBelow(&tilted, body::kRightElbow, AxisAngle(60, {0, 1, 0}));  // right forearm toward the camera
  std::vector<Pose2D> image;
  for (int f = 0; f < 40; ++f) {
    Pose3D drifted = tilted;
    float phase = 0;
    for (int j : {body::kLeftKnee, body::kRightKnee, body::kLeftWrist}) {
      drifted[j].y += 0.02f * std::sin(2 * static_cast<float>(M_PI) * f / 40 + phase);
      phase += 2.1f;
    }
    image.push_back(Project(drifted));
  }
  const auto worst_false_dz = [&](const LiftOptions& options, double* forearm_dz) {
    auto result = LiftSequenceDetailed(image, kFps, TruthScale(), Facing::kFront, options);
    EXPECT_TRUE(result.has_value());
    double worst = 0;
    *forearm_dz = 1e9;
    for (const Pose3D& pose : result->poses) {
      for (int j : {body::kLeftKnee, body::kRightKnee, body::kLeftWrist}) {
        worst = std::max(worst, static_cast<double>(std::abs(pose[j].z - pose[body::kParents[j]].z)));
      }
      *forearm_dz = std::min(*forearm_dz, static_cast<double>(pose[body::kRightWrist].z - pose[body::kRightElbow].z));
    }
    return worst;
  };
  double forearm_exact_m = 0, forearm_default_m = 0;
  EXPECT_GT(worst_false_dz(ExactImage(), &forearm_exact_m), 0.12);  // what the margin is for
  EXPECT_LT(worst_false_dz(LiftOptions{}, &forearm_default_m), 0.03);
  const double truth_forearm_m = tilted[body::kRightWrist].z - tilted[body::kRightElbow].z;
  ASSERT_GT(truth_forearm_m, 0.15);
  EXPECT_NEAR(forearm_exact_m, truth_forearm_m, 1e-3);
  EXPECT_GT(forearm_default_m, 0.5 * truth_forearm_m);
}

// A body walking across the image, turned 60 degrees toward its direction of travel: its shoulder and hip
// lines are well out of the image plane, and no joint limit says which shoulder is the near one. People walk
// forward, so travelling right the subject's left side is the far one; travelling left, the near one.
TEST(Lift, DirectionOfTravelTurnsTheShouldersAndHips) {
  for (const double direction : {1.0, -1.0}) {
    std::vector<Pose2D> image;
    std::vector<Pose3D> truth;
    for (int f = 0; f < 45; ++f) {
      Pose3D pose = RestPose();
      // Turned to face +x when travelling right: yaw +60 degrees about y (forward +z -> +x).
      const glm::quat turn = AxisAngle(direction * 60, {0, 1, 0});
      for (glm::vec3& p : pose) p = turn * p + glm::vec3(direction * 0.04f * f, 0, 0);  // 1.2 m/s at kFps
      truth.push_back(pose);
      image.push_back(Project(pose));
    }
    BodyScale scale = TruthScale();
    scale.origin_u_px = image[0].joint_in_image_px[body::kAbdomen].x;
    auto lifted = LiftSequence(image, kFps, scale, Facing::kFront, ExactImage());
    ASSERT_TRUE(lifted.has_value());
    for (size_t f = 0; f < truth.size(); ++f) {
      for (int j : {body::kLeftShoulder, body::kRightShoulder, body::kLeftHip, body::kRightHip}) {
        // Within the torso's deadband (the first 10 % of foreshortening gives no depth), so ~3 cm short.
        const float true_z = TruthRelative(truth[f], j).z;
        EXPECT_GT((*lifted)[f][j].z * true_z, 0) << "frame " << f << " joint " << j;
        EXPECT_NEAR((*lifted)[f][j].z, true_z, 0.035) << "frame " << f << " joint " << j;
      }
    }
    // Without the cue the turn is a coin toss, so it gets no depth.
    LiftOptions no_cue = ExactImage();
    no_cue.travel_weight = 0;
    auto blind = LiftSequence(image, kFps, scale, Facing::kFront, no_cue);
    ASSERT_TRUE(blind.has_value());
    for (const Pose3D& pose : *blind) {
      for (int j : {body::kLeftShoulder, body::kRightShoulder, body::kLeftHip, body::kRightHip}) {
        EXPECT_NEAR(pose[j].z, 0, 1e-3) << body::kFileNames[j];
      }
    }
  }
}

// ---- Check on a shared clip: lift the truth's 2D and compare with its 3D (skips without ../shared). ----

// Mean distance after the best similarity transform of `lifted` onto `truth` (Umeyama).
double ProcrustesError(const Pose3D& lifted, const Pose3D& truth) {
  cv::Vec3d mean_a(0, 0, 0), mean_b(0, 0, 0);
  const int n = body::kJointCount;
  for (int j = 0; j < n; ++j) {
    mean_a += cv::Vec3d(lifted[j].x, lifted[j].y, lifted[j].z) / n;
    mean_b += cv::Vec3d(truth[j].x, truth[j].y, truth[j].z) / n;
  }
  cv::Matx33d covariance = cv::Matx33d::zeros();
  double variance = 0;
  for (int j = 0; j < n; ++j) {
    const cv::Vec3d a = cv::Vec3d(lifted[j].x, lifted[j].y, lifted[j].z) - mean_a;
    const cv::Vec3d b = cv::Vec3d(truth[j].x, truth[j].y, truth[j].z) - mean_b;
    covariance += b * a.t();
    variance += a.dot(a);
  }
  cv::Matx33d u, vt;
  cv::Matx31d w;
  cv::SVD::compute(covariance, w, u, vt);
  cv::Matx33d d = cv::Matx33d::eye();
  if (cv::determinant(u * vt) < 0) d(2, 2) = -1;
  const cv::Matx33d rotation = u * d * vt;
  const double scale = (w(0) * d(0, 0) + w(1) * d(1, 1) + w(2) * d(2, 2)) / variance;
  double error = 0;
  for (int j = 0; j < n; ++j) {
    const cv::Vec3d a = cv::Vec3d(lifted[j].x, lifted[j].y, lifted[j].z) - mean_a;
    const cv::Vec3d b = cv::Vec3d(truth[j].x, truth[j].y, truth[j].z) - mean_b;
    error += cv::norm(scale * (rotation * a) - b) / n;
  }
  return error;
}

TEST(Lift, SharedClipsFromTruth2D) {
  const std::filesystem::path dir = std::filesystem::path(VID2RIG_SHARED_DIR) / "data" / "synthetic";
  if (!std::filesystem::exists(dir / "dribble.truth.json")) GTEST_SKIP() << "../shared absent: no synthetic clips";
  // Measured PA-MPJPE (fifteenth session), bounded at 1.2 x.
  struct Clip { const char* name; double measured_pa_m; };
  for (const auto& [name, measured_pa_m] : {Clip{"dribble", 0.0357}, Clip{"byebye", 0.0202}, Clip{"jump", 0.0808},
                                            Clip{"walk-across", 0.0397}}) {
    std::ifstream in(dir / (std::string(name) + ".truth.json"));
    if (!in) continue;
    const nlohmann::json truth = nlohmann::json::parse(in);
    if (truth.value("camera", "") != "ortho") continue;
    std::vector<Pose2D> image;
    std::vector<Pose3D> world;
    for (const auto& frame : truth["frames"]) {
      Pose2D& p = image.emplace_back();
      Pose3D& w = world.emplace_back();
      for (int j = 0; j < body::kJointCount; ++j) {
        p.joint_in_image_px[j] = cv::Point2f(frame["2d"][j][0].get<float>(), frame["2d"][j][1].get<float>());
        p.confidence[j] = 1;
        w[j] = glm::vec3(frame["3d"][j][0].get<float>(), frame["3d"][j][1].get<float>(), frame["3d"][j][2].get<float>());
      }
    }
    const BodyScale scale = EstimateBodyScale(image, truth["subject_height_m"].get<double>(), 0);
    const LiftOptions options = ExactImage();
    const double fps = truth.value("fps", kFps);
    auto lifted = LiftSequence(image, fps, scale, Facing::kFront, options);
    ASSERT_TRUE(lifted.has_value());
    // Also the sign-blind baseline (the paper's |dz|) to show what the sign rules buy.
    auto detailed = LiftSequenceDetailed(image, fps, scale, Facing::kFront, options);
    double pa = 0, z_error = 0, mpjpe = 0, pa_flat = 0, pa_unsigned = 0;
    for (size_t f = 0; f < world.size(); ++f) {
      pa += ProcrustesError((*lifted)[f], world[f]) / world.size();
      Pose3D flat = (*lifted)[f], unsigned_dz = flat;
      for (int j = 0; j < body::kJointCount; ++j) {
        flat[j].z = 0;
        if (j > 0) {
          unsigned_dz[j].z = unsigned_dz[body::kParents[j]].z + static_cast<float>(detailed->abs_dz_m[f][j]);
        }
      }
      pa_flat += ProcrustesError(flat, world[f]) / world.size();
      pa_unsigned += ProcrustesError(unsigned_dz, world[f]) / world.size();
      const glm::vec3 hips_lifted = ((*lifted)[f][body::kLeftHip] + (*lifted)[f][body::kRightHip]) * 0.5f;
      const glm::vec3 hips_truth = (world[f][body::kLeftHip] + world[f][body::kRightHip]) * 0.5f;
      for (int j = 0; j < body::kJointCount; ++j) {
        const glm::vec3 e = ((*lifted)[f][j] - hips_lifted) - (world[f][j] - hips_truth);
        mpjpe += glm::length(e) / (world.size() * body::kJointCount);
        z_error += std::abs(e.z) / (world.size() * body::kJointCount);
      }
    }
    std::printf("[ lift %-11s ] frames %zu  s %.2f (truth %.2f)  MPJPE %.1f mm  PA-MPJPE %.1f mm  |z err| %.1f mm"
                "  (PA-MPJPE with z = 0: %.1f mm, with unsigned dz: %.1f mm)\n",
                name, world.size(), scale.pixels_per_metre, truth["pixels_per_metre"].get<double>(), mpjpe * 1e3,
                pa * 1e3, z_error * 1e3, pa_flat * 1e3, pa_unsigned * 1e3);
    if (getenv("VID2RIG_LIFT_DETAIL")) {  // per-bone diagnosis
      for (int j = 1; j < body::kJointCount; ++j) {
        double true_l = 0, abs_err = 0;
        int sign_checked = 0, sign_wrong = 0;
        for (size_t f = 0; f < world.size(); ++f) {
          const glm::vec3 bone = world[f][j] - world[f][body::kParents[j]];
          true_l += glm::length(bone) / world.size();
          abs_err += std::abs(std::abs(bone.z) - detailed->abs_dz_m[f][j]) / world.size();
          const double lifted_dz = (*lifted)[f][j].z - (*lifted)[f][body::kParents[j]].z;
          if (std::abs(bone.z) > 0.05) ++sign_checked, sign_wrong += bone.z * lifted_dz < 0;
        }
        std::printf("   %-15s L %.3f (truth %.3f)  ||dz| err| %.3f  wrong sign %d / %d\n", std::string(body::kFileNames[j]).c_str(),
                    scale.bone_length_m[j], true_l, abs_err, sign_wrong, sign_checked);
      }
    }
    EXPECT_LT(pa, 1.2 * measured_pa_m) << name;
    // Depth recovery must help: better than the same x, y with z = 0, and the sign rules better than the
    // paper's unsigned |dz|.
    EXPECT_LT(pa, 0.9 * pa_flat) << name;
    EXPECT_LT(pa, 0.9 * pa_unsigned) << name;
  }
}

}  // namespace
}  // namespace vid2rig
