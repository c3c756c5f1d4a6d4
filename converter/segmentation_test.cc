#include "converter/segmentation.h"

#include <algorithm>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace vid2rig {
namespace {

constexpr int kWidth = 640, kHeight = 480, kFloorY = 300;
const cv::Scalar kFloorBgr(130, 90, 120);

// A textured wall (coloured blocks over fine texture) above a plain floor.
cv::Mat Background() {
  cv::Mat background(kHeight, kWidth, CV_8UC3);
  cv::RNG rng(7);
  cv::Mat texture(kHeight, kWidth, CV_8UC3);
  rng.fill(texture, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(12));
  cv::GaussianBlur(texture, texture, cv::Size(), 2);
  background.setTo(cv::Scalar(200, 190, 185));
  for (int i = 0; i < 12; ++i) {
    const cv::Point corner(rng.uniform(0, kWidth), rng.uniform(0, kFloorY));
    cv::rectangle(background, cv::Rect(corner, cv::Size(rng.uniform(20, 120), rng.uniform(20, 90))),
                  cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255)), cv::FILLED);
  }
  background(cv::Rect(0, kFloorY, kWidth, kHeight - kFloorY)).setTo(kFloorBgr);
  background += texture;
  return background;
}

// A figure whose trousers are within a few levels of the floor's colour; returns its true mask.
cv::Mat DrawFigure(cv::Mat* frame, int centre_x) {
  cv::Mat mask = cv::Mat::zeros(kHeight, kWidth, CV_8U);
  const auto paint = [&](const cv::Mat& part, const cv::Scalar& colour, double texture_sigma) {
    cv::Mat texture(kHeight, kWidth, CV_8UC3);
    cv::RNG rng(11);
    rng.fill(texture, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(texture_sigma));
    cv::Mat painted(kHeight, kWidth, CV_8UC3, colour);
    cv::add(painted, texture, painted);
    painted.copyTo(*frame, part);
    mask |= part;
  };
  cv::Mat part = cv::Mat::zeros(kHeight, kWidth, CV_8U);
  cv::circle(part, {centre_x, 95}, 22, 255, cv::FILLED);
  paint(part, cv::Scalar(110, 140, 200), 6);  // head
  part.setTo(0);
  cv::rectangle(part, cv::Rect(centre_x - 40, 118, 80, 130), 255, cv::FILLED);
  cv::line(part, {centre_x - 40, 130}, {centre_x - 75, 240}, 255, 18);
  cv::line(part, {centre_x + 40, 130}, {centre_x + 75, 240}, 255, 18);
  paint(part, cv::Scalar(60, 160, 60), 10);  // shirt
  part.setTo(0);
  cv::line(part, {centre_x - 20, 250}, {centre_x - 28, 440}, 255, 26);
  cv::line(part, {centre_x + 20, 250}, {centre_x + 28, 440}, 255, 26);
  paint(part, kFloorBgr + cv::Scalar(7, -5, 6), 3);  // low-contrast trousers
  return mask;
}

cv::Mat WithNoise(const cv::Mat& image, int seed) {
  cv::Mat noise(image.size(), CV_16SC3), noisy;
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(3));
  image.convertTo(noisy, CV_16SC3);
  noisy += noise;
  noisy.convertTo(noisy, CV_8UC3);
  return noisy;
}

struct Scene {
  cv::Mat frame, truth;
};
Scene MakeScene(const cv::Mat& background, int centre_x, int seed) {
  Scene scene;
  cv::Mat clean = background.clone();
  scene.truth = DrawFigure(&clean, centre_x);
  scene.frame = WithNoise(clean, seed);
  return scene;
}

double LegIoU(const cv::Mat& a, const cv::Mat& b) {
  const cv::Rect legs(0, kFloorY, kWidth, kHeight - kFloorY);
  return MaskIoU(a(legs), b(legs));
}

TEST(Segmentation, PlateRecoversAFigureWithLowContrastLegs) {
  const cv::Mat background = Background();
  std::vector<cv::Mat> samples;
  for (int i = 0; i < 4; ++i) samples.push_back(MakeScene(background, 320, 100 + i).frame);
  const auto model = BackgroundFromPlate(WithNoise(background, 1), samples, {});
  ASSERT_TRUE(model.has_value()) << model.error().message;
  EXPECT_EQ(model->method, "plate");
  // The measured noise is the blurred frame's, well under the 3 levels of raw noise.
  const cv::Vec3f sigma = model->noise_sigma.at<cv::Vec3f>(0, 0);
  EXPECT_GT(sigma[0], 0.4f);
  EXPECT_LT(sigma[0], 3.0f);

  const Scene scene = MakeScene(background, 320, 42);
  Segmenter segmenter(*model, {});
  const Silhouette silhouette = segmenter.Segment(scene.frame);
  ASSERT_TRUE(silhouette.found);
  EXPECT_EQ(silhouette.method, "plate");
  EXPECT_EQ(silhouette.people, 1);
  EXPECT_GT(MaskIoU(silhouette.mask, scene.truth), 0.9);
  EXPECT_GT(LegIoU(silhouette.mask, scene.truth), 0.85) << "the low-contrast legs were lost";
  EXPECT_EQ(silhouette.box, cv::boundingRect(silhouette.mask));
}

TEST(Segmentation, AFixedThresholdWouldLoseTheLegs) {
  // What the noise-calibrated hysteresis buys: the legs differ from the floor by under 8 levels.
  const cv::Mat background = Background();
  const Scene scene = MakeScene(background, 320, 42);
  cv::Mat diff;
  cv::absdiff(scene.frame, WithNoise(background, 1), diff);
  cv::Mat gray;
  cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
  const cv::Mat fixed = gray > 25;
  EXPECT_LT(LegIoU(fixed, scene.truth), 0.3);
}

TEST(Segmentation, TemporalMedianOfAWalkingPersonIsTheEmptyScene) {
  const cv::Mat background = Background();
  std::vector<cv::Mat> samples;
  for (int i = 0; i < 9; ++i) samples.push_back(MakeScene(background, 90 + 58 * i, 200 + i).frame);
  const auto model = BackgroundFromSamples(samples, {});
  ASSERT_TRUE(model.has_value()) << model.error().message;
  EXPECT_EQ(model->method, "temporal median") << model->note;
  cv::Mat diff;
  cv::absdiff(model->background_bgr, background, diff);
  EXPECT_LT(cv::mean(diff)[0], 3.0);
  const Scene scene = MakeScene(background, 250, 77);
  Segmenter segmenter(*model, {});
  const Silhouette silhouette = segmenter.Segment(scene.frame);
  ASSERT_TRUE(silhouette.found);
  EXPECT_GT(MaskIoU(silhouette.mask, scene.truth), 0.9);
  EXPECT_GT(LegIoU(silhouette.mask, scene.truth), 0.8);
}

TEST(Segmentation, APersonWhoNeverMovesIsDetectedAndTheMedianRefused) {
  const cv::Mat background = Background();
  std::vector<cv::Mat> samples;
  for (int i = 0; i < 9; ++i) samples.push_back(MakeScene(background, 320, 300 + i).frame);
  const auto model = BackgroundFromSamples(samples, {});
  ASSERT_TRUE(model.has_value());
  EXPECT_EQ(model->method, "none");
  EXPECT_NE(model->warning.find("stays in place"), std::string::npos) << model->warning;
  EXPECT_NE(model->warning.find("--background"), std::string::npos) << "says what to do: " << model->warning;
}

TEST(Segmentation, APersonWhoStaysNearOnePlaceIsFoundWhereTheyAreNotInTheirGhost) {
  // Swaying around x = 320 for the whole clip: the median keeps their trunk (a ghost). The clip
  // starts with them a step to the left, mostly outside that ghost, then they come back into it
  // (Pose2Sim cam01's case, where a ghost-shaped guess gave the wardrobe door).
  const cv::Mat background = Background();
  std::vector<cv::Mat> samples;
  for (int i = 0; i < 9; ++i) samples.push_back(MakeScene(background, 260 + 15 * i, 400 + i).frame);
  const auto model = BackgroundFromSamples(samples, {});
  ASSERT_TRUE(model.has_value());
  ASSERT_EQ(model->method, "temporal median") << model->note;
  ASSERT_FALSE(model->ghost.empty()) << "the scene is meant to leave a ghost";
  EXPECT_NE(model->warning.find("--background"), std::string::npos) << model->warning;
  Segmenter segmenter(*model, {});
  for (int step = 0; step <= 6; ++step) {
    const int centre_x = 200 + 20 * step;
    const Scene scene = MakeScene(background, centre_x, 500 + step);
    const Silhouette silhouette = segmenter.Segment(scene.frame);
    ASSERT_TRUE(silhouette.found) << "at x = " << centre_x;
    // Measured 0.92, 0.88, then 0.69-0.82, and 0.66 once fully back in the ghost, where nothing tells the
    // low-contrast trousers from the floor. Seeding from the ghost's shape gave 0 on the first frame, then
    // 0.42-0.66. (grabCut is deterministic: RunGrabCut fixes OpenCV's random state for the call.)
    const double iou = MaskIoU(silhouette.mask, scene.truth);
    EXPECT_GT(iou, centre_x < 240 ? 0.8 : 0.6) << "at x = " << centre_x;
  }
}

TEST(Segmentation, EmptySceneGivesNoSilhouetteAndTwoPeopleAreCounted) {
  const cv::Mat background = Background();
  const auto model = BackgroundFromPlate(background, {WithNoise(background, 3)}, {});
  ASSERT_TRUE(model.has_value());
  Segmenter segmenter(*model, {});
  EXPECT_FALSE(segmenter.Segment(WithNoise(background, 4)).found);

  cv::Mat two = background.clone();
  const cv::Mat first = DrawFigure(&two, 160);
  const cv::Mat second = DrawFigure(&two, 470);
  const Silhouette silhouette = segmenter.Segment(WithNoise(two, 5));
  ASSERT_TRUE(silhouette.found);
  EXPECT_EQ(silhouette.people, 2);
  // One of the two is followed, whole, and not the other.
  const double iou_first = MaskIoU(silhouette.mask, first), iou_second = MaskIoU(silhouette.mask, second);
  std::printf("IoU with the first figure %.2f, with the second %.2f\n", iou_first, iou_second);
  EXPECT_GT(std::max(iou_first, iou_second), 0.8);
  EXPECT_LT(std::min(iou_first, iou_second), 0.05);
  EXPECT_LT(silhouette.box.width, 200);
}

TEST(Segmentation, PlateOfTheWrongSizeIsAnInputError) {
  const auto model = BackgroundFromPlate(cv::Mat(100, 100, CV_8UC3, cv::Scalar::all(0)), {Background()}, {});
  ASSERT_FALSE(model.has_value());
  EXPECT_EQ(model.error().kind, ErrorKind::kInput);
}

TEST(CleanMask, HysteresisKeepsWeakPixelsOnlyWhenAttachedToStrongOnes) {
  cv::Mat distance = cv::Mat::zeros(200, 200, CV_32F);
  distance(cv::Rect(40, 40, 40, 40)).setTo(20);   // strong body
  distance(cv::Rect(50, 80, 20, 60)).setTo(4);    // weak leg attached to it
  distance(cv::Rect(140, 40, 40, 40)).setTo(4);   // weak blob on its own
  int people = 0;
  const cv::Mat mask = CleanMask(distance, {}, &people);
  EXPECT_EQ(people, 1);
  EXPECT_EQ(mask.at<uint8_t>(120, 60), 255);
  EXPECT_EQ(mask.at<uint8_t>(60, 160), 0);
}

TEST(Segmenter, WithoutABackgroundAnEmptyFrameGivesNothing) {
  BackgroundModel model;
  model.method = "none";
  Segmenter segmenter(model, {});
  const Silhouette silhouette = segmenter.Segment(cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(90)));
  EXPECT_FALSE(silhouette.found);
  EXPECT_EQ(silhouette.people, 0);
}

}  // namespace
}  // namespace vid2rig
