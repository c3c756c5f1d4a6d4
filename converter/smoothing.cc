#include "converter/smoothing.h"

#include <algorithm>
#include <cmath>

namespace vid2rig {

bool SmoothingOptions::Check() const {
  return cutoff_hz > 0 && min_cutoff > 0 && beta >= 0 && d_cutoff > 0;
}

namespace {

// One second-order low-pass section (transposed direct form II), a0 = 1.
struct Biquad {
  double b0, b1, b2, a1, a2;

  // Runs over values in place, starting from the steady state of a constant input equal to the first value
  // (so the filter does not ring up from zero).
  void Run(std::vector<double>* values) const {
    if (values->empty()) return;
    const double c = values->front();
    double z2 = (b2 - a2) * c;
    double z1 = (b1 - a1) * c + z2;
    for (double& x : *values) {
      const double y = b0 * x + z1;
      z1 = b1 * x - a1 * y + z2;
      z2 = b2 * x - a2 * y;
      x = y;
    }
  }
};

// Butterworth 2nd-order low pass by the bilinear transform with prewarping.
Biquad ButterworthLowPass(double cutoff_hz, double fps) {
  const double k = std::tan(M_PI * cutoff_hz / fps);
  const double q = 1 / std::sqrt(2.0);
  const double norm = 1 / (1 + k / q + k * k);
  Biquad f;
  f.b0 = k * k * norm;
  f.b1 = 2 * f.b0;
  f.b2 = f.b0;
  f.a1 = 2 * (k * k - 1) * norm;
  f.a2 = (1 - k / q + k * k) * norm;
  return f;
}

// Two passes lower the -3 dB point, so the design cutoff is the one asked for divided by this (Winter's
// correction, (sqrt(2) - 1)^(1/4) = 0.802) to put the combined -3 dB point where asked.
double WinterFactor() { return std::pow(std::sqrt(2.0) - 1, 0.25); }

// The biomechanics "4th-order zero-lag Butterworth" (Winter): a 2nd-order filter run forward and backward.
void ZeroLagButterworth(std::vector<double>* values, double fps, double cutoff_hz) {
  const int n = static_cast<int>(values->size());
  if (n < 4 || cutoff_hz >= ButterworthMaxCutoffHz(fps)) return;
  const double design_hz = cutoff_hz / WinterFactor();
  // Odd reflection at both ends, as scipy's filtfilt, so the ends keep their value and slope. In double
  // before the cast: fps / cutoff_hz overflows an int for a tiny cutoff.
  const int pad = static_cast<int>(std::min<double>(n - 1, 3 * std::ceil(fps / cutoff_hz)));
  std::vector<double> padded;
  padded.reserve(n + 2 * pad);
  const double first = values->front(), last = values->back();
  for (int i = pad; i >= 1; --i) padded.push_back(2 * first - (*values)[i]);
  padded.insert(padded.end(), values->begin(), values->end());
  for (int i = 1; i <= pad; ++i) padded.push_back(2 * last - (*values)[n - 1 - i]);
  const Biquad filter = ButterworthLowPass(design_hz, fps);
  filter.Run(&padded);
  std::reverse(padded.begin(), padded.end());
  filter.Run(&padded);
  std::reverse(padded.begin(), padded.end());
  std::copy(padded.begin() + pad, padded.begin() + pad + n, values->begin());
}

double OneEuroAlpha(double cutoff_hz, double fps) { return 1 / (1 + fps / (2 * M_PI * cutoff_hz)); }

void OneEuro(std::vector<double>* values, double fps, const SmoothingOptions& o) {
  if (values->empty()) return;
  double x_hat = values->front(), dx_hat = 0;
  const double alpha_d = OneEuroAlpha(o.d_cutoff, fps);
  for (size_t i = 1; i < values->size(); ++i) {
    const double x = (*values)[i];
    dx_hat += alpha_d * ((x - x_hat) * fps - dx_hat);
    const double cutoff = o.min_cutoff + o.beta * std::abs(dx_hat);
    x_hat += OneEuroAlpha(cutoff, fps) * (x - x_hat);
    (*values)[i] = x_hat;
  }
}

// Applies SmoothSeries to every scalar coordinate `get(pose, joint, axis)` of a pose sequence.
template <typename PoseT, typename Ref>
void SmoothEach(std::vector<PoseT>* poses, int axes, double fps, const SmoothingOptions& options, Ref ref) {
  if (options.method == SmoothingMethod::kNone || poses->size() < 2) return;
  std::vector<double> series(poses->size());
  for (int j = 0; j < body::kJointCount; ++j) {
    for (int axis = 0; axis < axes; ++axis) {
      for (size_t f = 0; f < poses->size(); ++f) series[f] = ref((*poses)[f], j, axis);
      SmoothSeries(&series, fps, options);
      for (size_t f = 0; f < poses->size(); ++f) ref((*poses)[f], j, axis) = static_cast<float>(series[f]);
    }
  }
}

}  // namespace

double ButterworthMaxCutoffHz(double fps) { return 0.49 * fps * WinterFactor(); }

void SmoothSeries(std::vector<double>* values, double fps, const SmoothingOptions& options) {
  if (fps <= 0) return;
  switch (options.method) {
    case SmoothingMethod::kNone: return;
    case SmoothingMethod::kButterworth: ZeroLagButterworth(values, fps, options.cutoff_hz); return;
    case SmoothingMethod::kOneEuro: OneEuro(values, fps, options); return;
  }
}

void SmoothPoses2D(std::vector<Pose2D>* poses, double fps, const SmoothingOptions& options) {
  SmoothEach(poses, 2, fps, options, [](Pose2D& p, int j, int axis) -> float& {
    return axis == 0 ? p.joint_in_image_px[j].x : p.joint_in_image_px[j].y;
  });
}

void SmoothPoses3D(std::vector<Pose3D>* poses, double fps, const SmoothingOptions& options) {
  SmoothEach(poses, 3, fps, options, [](Pose3D& p, int j, int axis) -> float& { return p[j][axis]; });
}

}  // namespace vid2rig
