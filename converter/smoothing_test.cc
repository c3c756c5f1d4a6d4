#include "converter/smoothing.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace vid2rig {
namespace {

constexpr double kFps = 60;

std::vector<double> Sine(int n, double hz) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = std::sin(2 * M_PI * hz * i / kFps);
  return v;
}

double Rms(const std::vector<double>& a, const std::vector<double>& b, int skip = 0) {
  double sum = 0;
  for (size_t i = skip; i + skip < a.size(); ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(sum / (a.size() - 2 * skip));
}

TEST(Smoothing, ButterworthHasZeroLagAndRemovesNoise) {
  const std::vector<double> clean = Sine(600, 1.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.2);
  std::vector<double> noisy = clean;
  for (double& x : noisy) x += noise(rng);
  std::vector<double> smooth = noisy;
  SmoothSeries(&smooth, kFps, {});
  // The cross-correlation with the clean signal peaks at lag 0.
  int best_lag = 99;
  double best = -1e30;
  for (int lag = -10; lag <= 10; ++lag) {
    double c = 0;
    for (int i = 20; i < 580; ++i) c += smooth[i + lag] * clean[i];
    if (c > best) best = c, best_lag = lag;
  }
  EXPECT_EQ(best_lag, 0);
  EXPECT_LT(Rms(smooth, clean), 0.5 * Rms(noisy, clean));  // 6 of 30 Hz of white noise pass
  // A 1 Hz signal passes a 6 Hz low pass almost unchanged (no amplitude loss, no end effects).
  std::vector<double> pure = clean;
  SmoothSeries(&pure, kFps, {});
  EXPECT_LT(Rms(pure, clean), 0.01);
}

TEST(Smoothing, ButterworthCutsAtTheCutoff) {
  // The combined forward-backward filter is -3 dB (x 0.707) at the cutoff.
  std::vector<double> at_cutoff = Sine(1200, 6.0);
  SmoothSeries(&at_cutoff, kFps, {});
  double peak = 0;
  for (int i = 300; i < 900; ++i) peak = std::max(peak, std::abs(at_cutoff[i]));
  EXPECT_NEAR(peak, std::sqrt(0.5), 0.03);
}

// Above about 0.39 x the frame rate the design cutoff reaches Nyquist and the filter leaves the data as is.
TEST(Smoothing, ButterworthFiltersOnlyUnderItsMaximumCutoff) {
  EXPECT_NEAR(ButterworthMaxCutoffHz(30), 11.79, 0.01);
  std::vector<double> noisy;
  for (int i = 0; i < 120; ++i) noisy.push_back(std::sin(0.1 * i) + (i % 2 ? 0.3 : -0.3));
  SmoothingOptions options;
  for (const double cutoff_hz : {11.7, 11.8}) {
    options.cutoff_hz = cutoff_hz;
    std::vector<double> smoothed = noisy;
    SmoothSeries(&smoothed, 30, options);
    if (cutoff_hz < ButterworthMaxCutoffHz(30)) {
      EXPECT_NE(smoothed, noisy) << cutoff_hz;
    } else {
      EXPECT_EQ(smoothed, noisy) << cutoff_hz;
    }
  }
  // A tiny cutoff is safe (its reflection padding is clamped to the series).
  options.cutoff_hz = 1e-9;
  std::vector<double> flat = noisy;
  SmoothSeries(&flat, 30, options);
  for (double v : flat) EXPECT_TRUE(std::isfinite(v));
}

TEST(Smoothing, ButterworthKeepsConstantsAndRamps) {
  std::vector<double> constant(50, 3.5), ramp(50);
  for (int i = 0; i < 50; ++i) ramp[i] = 0.1 * i - 1;
  std::vector<double> a = constant, b = ramp;
  SmoothSeries(&a, 30, {});
  SmoothSeries(&b, 30, {});
  EXPECT_LT(Rms(a, constant), 1e-9);
  EXPECT_LT(Rms(b, ramp), 1e-3);
}

TEST(Smoothing, OneEuroConvergesAndSmooths) {
  SmoothingOptions options;
  options.method = SmoothingMethod::kOneEuro;
  std::vector<double> step(120, 0.0);
  for (int i = 10; i < 120; ++i) step[i] = 1;
  SmoothSeries(&step, kFps, options);
  EXPECT_NEAR(step.back(), 1, 1e-3);
  EXPECT_LT(step[11], 0.5);  // it does smooth: no jump in one frame
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.1);
  std::vector<double> still(300, 2.0), noisy = still;
  for (double& x : noisy) x += noise(rng);
  std::vector<double> smooth = noisy;
  SmoothSeries(&smooth, kFps, options);
  EXPECT_LT(Rms(smooth, still, 30), 0.5 * Rms(noisy, still, 30));
}

TEST(Smoothing, NoneIsIdentityAndPosesAreSmoothedPerCoordinate) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> any(-5, 5);
  std::vector<Pose2D> poses2d(30);
  std::vector<Pose3D> poses3d(30);
  for (auto& p : poses2d) {
    for (auto& q : p.joint_in_image_px) q = cv::Point2f(any(rng), any(rng));
  }
  for (auto& p : poses3d) {
    for (auto& q : p) q = glm::vec3(any(rng), any(rng), any(rng));
  }
  SmoothingOptions none;
  none.method = SmoothingMethod::kNone;
  auto a = poses2d;
  auto b = poses3d;
  SmoothPoses2D(&a, 30, none);
  SmoothPoses3D(&b, 30, none);
  for (size_t f = 0; f < a.size(); ++f) {
    for (int j = 0; j < body::kJointCount; ++j) {
      EXPECT_EQ(a[f].joint_in_image_px[j], poses2d[f].joint_in_image_px[j]);
      EXPECT_EQ(b[f][j], poses3d[f][j]);
    }
  }
  // Butterworth on a constant pose sequence with one coordinate moving: only that coordinate changes.
  std::vector<Pose3D> moving(40);
  for (size_t f = 0; f < moving.size(); ++f) {
    moving[f].fill(glm::vec3(1, 2, 3));
    moving[f][body::kLeftWrist].z = (f % 2) ? 1.f : -1.f;  // 15 Hz at 30 fps: removed
  }
  SmoothPoses3D(&moving, 30, {});
  for (size_t f = 5; f + 5 < moving.size(); ++f) {
    EXPECT_NEAR(moving[f][body::kLeftWrist].z, 0, 0.1);
    EXPECT_NEAR(moving[f][body::kHead].y, 2, 1e-5);
  }
  EXPECT_TRUE(SmoothingOptions{}.Check());
}

}  // namespace
}  // namespace vid2rig
