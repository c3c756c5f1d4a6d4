// converter/smoothing.h — joint trajectory smoothing: zero-lag Butterworth (offline) or One Euro (streaming).
#pragma once

#include <vector>

#include "converter/pose.h"

namespace vid2rig {

enum class SmoothingMethod { kNone, kButterworth, kOneEuro };

struct SmoothingOptions {
  SmoothingMethod method = SmoothingMethod::kButterworth;
  double cutoff_hz = 6;  // Butterworth, 4th order, run forward and backward (filtfilt): zero lag
  // One Euro (Casiez et al. 2012); beta is in 1 / (unit of the data), so pixels or metres.
  double min_cutoff = 1.0, beta = 0.007, d_cutoff = 1.0;
  bool Check() const;
};

// The zero-lag Butterworth's cutoffs below this filter at this frame rate: its design cutoff (cutoff_hz
// raised by Winter's correction, x 1.25) must stay under Nyquist, so about 0.39 x fps, in Hz.
double ButterworthMaxCutoffHz(double fps);

// In place, every joint coordinate as its own series. A Butterworth cutoff at or over
// ButterworthMaxCutoffHz leaves the data unchanged.
void SmoothPoses2D(std::vector<Pose2D>* poses, double fps, const SmoothingOptions& options);
void SmoothPoses3D(std::vector<Pose3D>* poses, double fps, const SmoothingOptions& options);

// One series in place (exposed for tests and for other per-frame signals).
void SmoothSeries(std::vector<double>* values, double fps, const SmoothingOptions& options);

}  // namespace vid2rig
