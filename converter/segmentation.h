// converter/segmentation.h — the person's silhouette in each frame: background model, then subtraction.
//
// Methods (Silhouette::method and BackgroundModel::method say which one ran):
//   "plate"            a clean background plate given by the user;
//   "temporal median"  per-pixel median of frames sampled across the clip (deterministic, offline); where
//                      the person stays near one place the median holds their ghost, and there the person
//                      is what matches the median and what differs from the known scene next to it
//                      (grabCut decides the rest, seeded by the previous frame's mask or a HOG box);
//   "mog2"             OpenCV's adaptive mixture model, for a live input;
//   "none"             no usable background (the person never leaves their place): HOG people
//                      detector box -> cv::grabCut, then the previous frame's mask seeds the next.
// Subtraction uses a colour distance in units of the measured sensor noise, hysteresis (strong seeds
// grow through weak pixels, so low-contrast limbs attached to the body survive), shadow suppression,
// morphology, the largest connected component, filled holes, and a grabCut refinement of the coarse mask.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "skeleton/status.h"

namespace vid2rig {

struct SegmentationOptions {
  int max_background_samples = 25;     // frames for the temporal median
  double blur_sigma_px = 1.5;          // pre-smoothing; the noise is measured after it
  double strong_threshold = 8.0;       // colour distance (noise sigmas) that seeds a foreground region
  double weak_threshold = 3.0;         // distance that may join a seeded region
  double shadow_min_brightness = 0.45; // shadow: darker than the background by this ratio range...
  double shadow_max_brightness = 0.92;
  double shadow_max_chroma = 0.04;     // ...with nearly the background's chromaticity
  double min_person_area = 0.002;      // smallest person, fraction of the frame area
  double min_moving_fraction = 0.5;    // a median background needs the person away from home this often
  // A pixel that is foreground in at least this share of the sampled frames is one the person covers
  // so often that the median there may hold their ghost, not the scene. Under half on purpose: a ghost
  // drawn too small leaves person-coloured median pixels (Pose2Sim cam01's shorts) outside it, where
  // they pass for scene (cam01's 2D mean error when this was chosen, before the ghost path's review
  // fixes: 9.4 % at 0.4, 6.2 % at 0.3; 6.0 % now).
  double ghost_min_frequency = 0.3;
  int max_working_dimension_px = 1280; // larger frames are segmented downscaled, the mask scaled back
  bool refine = true;                  // grabCut refinement of the coarse mask
  int refine_max_dimension_px = 480;   // grabCut runs on a downscaled region of interest
  int refine_iterations = 2;
  bool Check() const {
    return max_background_samples >= 3 && blur_sigma_px >= 0 && strong_threshold > weak_threshold &&
           weak_threshold > 0 && shadow_min_brightness > 0 && shadow_min_brightness < shadow_max_brightness &&
           shadow_max_brightness <= 1 && shadow_max_chroma >= 0 && min_person_area > 0 && min_person_area < 1 &&
           min_moving_fraction >= 0 && min_moving_fraction <= 1 && ghost_min_frequency > 0 && ghost_min_frequency < 1 &&
           max_working_dimension_px >= 128 && refine_max_dimension_px >= 64 &&
           refine_iterations >= 1;
  }
};

struct BackgroundModel {
  cv::Mat background_bgr;  // CV_8UC3; empty for "mog2" and "none"
  cv::Mat noise_sigma;     // CV_32FC3, per pixel and channel, of the blurred frame minus the background
  std::string method;      // "plate" | "temporal median" | "mog2" | "none"
  // "temporal median" only, CV_8U 0/255 or empty: where the person stayed so long that the median may show
  // them (their ghost, dilated). There the background is unknown: the previous frame's mask (or a people
  // detector box, or else where the frame matches the median) and grabCut's colour models decide.
  cv::Mat ghost;
  std::string note;        // why a method was chosen or what to watch for; empty when all is well
  // A choice that costs accuracy, and what the user can do about it (a plate); empty when there is none.
  // The command line shows it as a warning, not a note: without the plate the rig can be much worse.
  std::string warning;
};

// A user's clean plate; `samples` (frames of the clip, may be empty) calibrate the noise and check the
// plate's size.
Expected<BackgroundModel> BackgroundFromPlate(const cv::Mat& plate_bgr, const std::vector<cv::Mat>& samples,
                                              const SegmentationOptions& options);
// Temporal median of frames spread across the clip. When the person stays in place (they would become
// part of the background) the model comes back with method "none" and a note saying so; when they
// stay near one place (balancing, turning) the median keeps a ghost of them, returned in `ghost`.
Expected<BackgroundModel> BackgroundFromSamples(const std::vector<cv::Mat>& samples, const SegmentationOptions& options);
// For a live camera: MOG2, learning as frames come.
BackgroundModel AdaptiveBackground();

struct Silhouette {
  cv::Mat mask;     // CV_8U 0/255, frame size: the followed person only
  cv::Rect box;     // bounding box of the mask
  bool found = false;
  int people = 0;   // person-sized blobs seen (the largest is followed)
  std::string method;
};

class Segmenter {
 public:
  Segmenter(BackgroundModel model, const SegmentationOptions& options);
  Segmenter(Segmenter&&) noexcept;
  Segmenter& operator=(Segmenter&&) noexcept;
  ~Segmenter();
  // Stateful: the previous mask seeds the detector-free method; MOG2 learns.
  Silhouette Segment(const cv::Mat& frame_bgr);
  const BackgroundModel& model() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// Building blocks, exposed for tests and the pipeline.
// Colour distance of a frame from the background in noise sigmas (CV_32F), after blur and after
// removing a global brightness offset (flicker); shadow pixels are set to 0.
cv::Mat NoiseDistance(const cv::Mat& frame_bgr, const BackgroundModel& model, const SegmentationOptions& options);
// Hysteresis threshold + open/close + largest blob + holes filled. `people` gets the person-sized blob count.
cv::Mat CleanMask(const cv::Mat& distance, const SegmentationOptions& options, int* people);
// The largest 8-connected blob of a 0/255 mask, holes filled (empty mask stays empty).
cv::Mat LargestBlobFilled(const cv::Mat& mask);
// Moves a point outside a 0/255 mask to the nearest mask pixel within `radius` pixels; true if it moved
// (false when it was inside, the mask is empty or nothing is that near).
bool PullInside(const cv::Mat& mask, int radius, cv::Point2f* p);
// Intersection over union of two 0/255 masks (1 when both are empty).
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

// The [first, last] x of each horizontal run of mask pixels (CV_8U, non-zero) on row y, left to right; none
// for a row outside the image.
std::vector<std::pair<int, int>> MaskRowRuns(const cv::Mat& mask, int y);

}  // namespace vid2rig
