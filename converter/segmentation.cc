#include "converter/segmentation.h"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/video/background_segm.hpp>

namespace vid2rig {
namespace {

constexpr float kMinSigma = 0.5f;  // 8-bit levels; keeps the distance finite on a perfectly clean plate

cv::Mat BlurredFloat(const cv::Mat& bgr, double sigma_px) {
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3);
  if (sigma_px > 0) cv::GaussianBlur(f, f, cv::Size(), sigma_px);
  return f;
}

float MedianOf(std::vector<float>* values) {
  if (values->empty()) return 0;
  auto mid = values->begin() + values->size() / 2;
  std::nth_element(values->begin(), mid, values->end());
  return *mid;
}

// Per-channel median of (frame - background) over a pixel grid: a global brightness offset (flicker,
// auto exposure) that the person, covering well under half the frame, does not move.
cv::Vec3f GlobalOffset(const cv::Mat& frame_f, const cv::Mat& background_f) {
  std::vector<float> diffs[3];
  const int step = std::max(1, std::min(frame_f.rows, frame_f.cols) / 120);
  for (int y = 0; y < frame_f.rows; y += step) {
    const auto* f = frame_f.ptr<cv::Vec3f>(y);
    const auto* b = background_f.ptr<cv::Vec3f>(y);
    for (int x = 0; x < frame_f.cols; x += step) {
      for (int c = 0; c < 3; ++c) diffs[c].push_back(f[x][c] - b[x][c]);
    }
  }
  return {MedianOf(&diffs[0]), MedianOf(&diffs[1]), MedianOf(&diffs[2])};
}

// Robust per-channel noise of blurred samples around the background (1.4826 x median absolute deviation,
// pooled over samples and a pixel grid). With no samples, a conservative default.
cv::Vec3f GlobalNoise(const cv::Mat& background_f, const std::vector<cv::Mat>& samples, double blur_sigma_px) {
  if (samples.empty()) return {3, 3, 3};
  std::vector<float> deviations[3];
  for (const cv::Mat& sample : samples) {
    const cv::Mat frame_f = BlurredFloat(sample, blur_sigma_px);
    const cv::Vec3f offset = GlobalOffset(frame_f, background_f);
    const int step = std::max(1, std::min(frame_f.rows, frame_f.cols) / 160);
    for (int y = 0; y < frame_f.rows; y += step) {
      const auto* f = frame_f.ptr<cv::Vec3f>(y);
      const auto* b = background_f.ptr<cv::Vec3f>(y);
      for (int x = 0; x < frame_f.cols; x += step) {
        for (int c = 0; c < 3; ++c) deviations[c].push_back(std::abs(f[x][c] - b[x][c] - offset[c]));
      }
    }
  }
  cv::Vec3f sigma;
  for (int c = 0; c < 3; ++c) sigma[c] = std::max(kMinSigma, 1.4826f * MedianOf(&deviations[c]));
  return sigma;
}

cv::Mat Disk(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

int MorphologyRadius(const cv::Size& size) { return std::max(1, static_cast<int>(std::lround(std::min(size.width, size.height) / 240.0))); }

cv::Mat FillHoles(const cv::Mat& mask) {
  cv::Mat padded;
  cv::copyMakeBorder(mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::Mat outside = padded.clone();
  cv::floodFill(outside, cv::Point(0, 0), 255);
  cv::Mat holes = ~outside;
  cv::Mat filled = padded | holes;
  return filled(cv::Rect(1, 1, mask.cols, mask.rows)).clone();
}

// Blob areas of a 0/255 mask (labels from 1) and the label image.
std::vector<int> BlobAreas(const cv::Mat& mask, cv::Mat* labels) {
  cv::Mat stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, *labels, stats, centroids, 8, CV_32S);
  std::vector<int> areas(n, 0);
  for (int i = 1; i < n; ++i) areas[i] = stats.at<int>(i, cv::CC_STAT_AREA);
  return areas;
}

int CountPeople(const std::vector<int>& areas, double min_area_px) {
  const int largest = areas.empty() ? 0 : *std::max_element(areas.begin(), areas.end());
  int people = 0;
  for (size_t i = 1; i < areas.size(); ++i) {
    if (areas[i] >= min_area_px && areas[i] >= 0.25 * largest) ++people;
  }
  return people;
}

cv::Rect PaddedBox(const cv::Rect& box, double fraction, const cv::Size& size) {
  const int pad = static_cast<int>(std::lround(fraction * std::max(box.width, box.height))) + 2;
  cv::Rect padded(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad);
  return padded & cv::Rect(0, 0, size.width, size.height);
}

// grabCut over a downscaled region of interest, seeded by a label mask (GC_* values) of frame size.
// Returns the 0/255 foreground at frame size; empty if grabCut could not run.
cv::Mat RunGrabCut(const cv::Mat& frame_bgr, const cv::Mat& seed_labels, const cv::Rect& roi, int max_dimension,
                   int iterations) {
  const double scale = std::min(1.0, double(max_dimension) / std::max(roi.width, roi.height));
  cv::Mat image = frame_bgr(roi), labels = seed_labels(roi);
  if (scale < 1) {
    cv::resize(image, image, cv::Size(), scale, scale, cv::INTER_AREA);
    cv::resize(labels, labels, image.size(), 0, 0, cv::INTER_NEAREST);
  } else {
    labels = labels.clone();
  }
  const bool has_fg = cv::countNonZero((labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD)) > 0;
  const bool has_bg = cv::countNonZero((labels == cv::GC_BGD) | (labels == cv::GC_PR_BGD)) > 0;
  if (!has_fg || !has_bg) return {};
  cv::Mat bgd_model, fgd_model;
  // grabCut seeds its colour models' k-means from OpenCV's global random state: fix it for the call (and
  // put it back), so that a frame's mask does not depend on what ran before it.
  const uint64 saved_state = cv::theRNG().state;
  cv::theRNG().state = 0x9e3779b97f4a7c15ULL;
  bool ok = true;
  try {  // grabCut throws on degenerate colour models; a refinement that fails keeps the coarse mask
    cv::grabCut(image, labels, cv::Rect(), bgd_model, fgd_model, iterations, cv::GC_INIT_WITH_MASK);
  } catch (const cv::Exception&) {
    ok = false;
  }
  cv::theRNG().state = saved_state;
  if (!ok) return {};
  cv::Mat fg = ((labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD));
  if (scale < 1) cv::resize(fg, fg, roi.size(), 0, 0, cv::INTER_NEAREST);
  cv::Mat full = cv::Mat::zeros(frame_bgr.size(), CV_8U);
  fg.copyTo(full(roi));
  return full;
}

// Labels for grabCut from a coarse mask: sure foreground well inside it, probable foreground on it and
// on `likely` pixels near it, probable background in a band around it, background beyond it wherever
// the pixel matches the background (`matches`). grabCut's colour models then decide only the ambiguous
// pixels, so a busy background cannot pull regions of itself into the person, and the edge the blurred
// distance widened is cut back to the colour edge. Empty `likely`/`matches` are ignored.
cv::Mat SeedLabels(const cv::Mat& coarse, const cv::Mat& likely, const cv::Mat& matches, int band_px) {
  cv::Mat labels(coarse.size(), CV_8U, cv::Scalar(cv::GC_BGD));
  cv::Mat near_mask;
  cv::dilate(coarse, near_mask, Disk(band_px));
  labels.setTo(cv::GC_PR_BGD, near_mask);
  if (!likely.empty()) labels.setTo(cv::GC_PR_FGD, likely & near_mask);
  labels.setTo(cv::GC_PR_FGD, coarse);
  cv::Mat inner;
  cv::erode(coarse, inner, Disk(std::max(1, band_px / 2)));
  labels.setTo(cv::GC_FGD, inner);
  // Background-coloured pixels the clean-up closed over (armpits, the gap under the crotch) stay open to
  // grabCut even deep inside the coarse mask.
  if (!matches.empty()) {
    labels.setTo(cv::GC_BGD, matches & ~coarse);
    labels.setTo(cv::GC_PR_BGD, matches & coarse);
  }
  return labels;
}

void FinishSilhouette(cv::Mat mask, int people, const std::string& method, double min_area_px, Silhouette* out) {
  out->mask = std::move(mask);
  out->method = method;
  out->people = people;
  const int area = cv::countNonZero(out->mask);
  out->found = area >= min_area_px;
  out->box = out->found ? cv::boundingRect(out->mask) : cv::Rect();
  if (!out->found) out->people = 0;
}

}  // namespace

cv::Mat LargestBlobFilled(const cv::Mat& mask) {
  cv::Mat labels;
  const std::vector<int> areas = BlobAreas(mask, &labels);
  if (areas.size() <= 1) return cv::Mat::zeros(mask.size(), CV_8U);
  const int best = static_cast<int>(std::max_element(areas.begin() + 1, areas.end()) - areas.begin());
  return FillHoles(labels == best);
}

bool PullInside(const cv::Mat& mask, int radius, cv::Point2f* p) {
  if (mask.empty()) return false;
  const cv::Point pixel(std::clamp(cvRound(p->x), 0, mask.cols - 1), std::clamp(cvRound(p->y), 0, mask.rows - 1));
  if (mask.at<uchar>(pixel) != 0) return false;
  const cv::Rect roi = cv::Rect(pixel.x - radius, pixel.y - radius, 2 * radius + 1, 2 * radius + 1) &
                       cv::Rect(0, 0, mask.cols, mask.rows);
  std::vector<cv::Point> inside;
  cv::findNonZero(mask(roi), inside);
  if (inside.empty()) return false;
  double best = 1e30;
  cv::Point2f nearest;
  for (const cv::Point& q : inside) {
    const cv::Point2f candidate(q.x + roi.x, q.y + roi.y);
    const double d = std::hypot(candidate.x - p->x, candidate.y - p->y);
    if (d < best) best = d, nearest = candidate;
  }
  *p = nearest;
  return true;
}

std::vector<std::pair<int, int>> MaskRowRuns(const cv::Mat& mask, int y) {
  std::vector<std::pair<int, int>> runs;
  if (y < 0 || y >= mask.rows) return runs;
  const uint8_t* row = mask.ptr<uint8_t>(y);
  for (int x = 0; x < mask.cols;) {
    if (!row[x]) {
      ++x;
      continue;
    }
    const int first = x;
    while (x < mask.cols && row[x]) ++x;
    runs.emplace_back(first, x - 1);
  }
  return runs;
}

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  const int uni = cv::countNonZero(a | b);
  return uni == 0 ? 1.0 : double(cv::countNonZero(a & b)) / uni;
}

cv::Mat NoiseDistance(const cv::Mat& frame_bgr, const BackgroundModel& model, const SegmentationOptions& options) {
  const cv::Mat frame_f = BlurredFloat(frame_bgr, options.blur_sigma_px);
  const cv::Mat background_f = BlurredFloat(model.background_bgr, options.blur_sigma_px);
  const cv::Vec3f offset = GlobalOffset(frame_f, background_f);
  cv::Mat distance(frame_bgr.size(), CV_32F);
  for (int y = 0; y < frame_f.rows; ++y) {
    const auto* f = frame_f.ptr<cv::Vec3f>(y);
    const auto* b = background_f.ptr<cv::Vec3f>(y);
    const auto* s = model.noise_sigma.ptr<cv::Vec3f>(y);
    float* d = distance.ptr<float>(y);
    for (int x = 0; x < frame_f.cols; ++x) {
      float sum = 0, f_sum = 0, b_sum = 0;
      for (int c = 0; c < 3; ++c) {
        const float z = (f[x][c] - b[x][c] - offset[c]) / s[x][c];
        sum += z * z;
        f_sum += f[x][c] - offset[c];
        b_sum += b[x][c];
      }
      d[x] = std::sqrt(sum / 3);  // RMS over channels: about 1 for pure noise
      // Shadow: darker than the background with the same chromaticity.
      const float ratio = b_sum > 1 ? f_sum / b_sum : 1;
      if (ratio >= options.shadow_min_brightness && ratio <= options.shadow_max_brightness && f_sum > 1) {
        float chroma = 0;
        for (int c = 0; c < 3; ++c) chroma += std::abs((f[x][c] - offset[c]) / f_sum - b[x][c] / b_sum);
        if (chroma <= options.shadow_max_chroma) d[x] = 0;
      }
    }
  }
  return distance;
}

namespace {

// The connected components of `candidates` that share at least one pixel with `seeds` (both CV_8U masks).
cv::Mat BlobsTouching(const cv::Mat& candidates, const cv::Mat& seeds) {
  cv::Mat labels;
  const std::vector<int> areas = BlobAreas(candidates, &labels);
  std::vector<uint8_t> touched(areas.size(), 0);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uint8_t* s = seeds.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x) {
      if (l[x] > 0 && s[x]) touched[l[x]] = 1;
    }
  }
  cv::Mat mask(candidates.size(), CV_8U);
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) m[x] = (l[x] > 0 && touched[l[x]]) ? 255 : 0;
  }
  return mask;
}

// Weak pixels (distance > weak_threshold) connected to strong ones.
cv::Mat Hysteresis(const cv::Mat& distance, const SegmentationOptions& options) {
  return BlobsTouching(distance > options.weak_threshold, distance > options.strong_threshold);
}

}  // namespace

cv::Mat CleanMask(const cv::Mat& distance, const SegmentationOptions& options, int* people) {
  cv::Mat mask = Hysteresis(distance, options);
  const int r = MorphologyRadius(mask.size());
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, Disk(r));
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, Disk(2 * r));
  cv::Mat blob_labels;
  const std::vector<int> areas = BlobAreas(mask, &blob_labels);
  if (people) *people = CountPeople(areas, options.min_person_area * mask.total());
  return LargestBlobFilled(mask);
}

Expected<BackgroundModel> BackgroundFromPlate(const cv::Mat& plate_bgr, const std::vector<cv::Mat>& samples,
                                              const SegmentationOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "segmentation: invalid options");
  if (plate_bgr.empty() || plate_bgr.type() != CV_8UC3) {
    return MakeError(ErrorKind::kInput, "background plate: not an 8-bit colour image");
  }
  for (const cv::Mat& s : samples) {
    if (s.size() != plate_bgr.size()) {
      return MakeError(ErrorKind::kInput, fmt::format("background plate is {}x{} but the video is {}x{}",
                                                      plate_bgr.cols, plate_bgr.rows, s.cols, s.rows));
    }
  }
  BackgroundModel model;
  model.background_bgr = plate_bgr.clone();
  model.method = "plate";
  const cv::Vec3f sigma = GlobalNoise(BlurredFloat(plate_bgr, options.blur_sigma_px), samples, options.blur_sigma_px);
  model.noise_sigma = cv::Mat(plate_bgr.size(), CV_32FC3, cv::Scalar(sigma[0], sigma[1], sigma[2]));
  if (samples.empty()) model.note = "no frames to calibrate the noise: assumed 3 levels";
  return model;
}

Expected<BackgroundModel> BackgroundFromSamples(const std::vector<cv::Mat>& samples, const SegmentationOptions& options) {
  if (!options.Check()) return MakeError(ErrorKind::kUsage, "segmentation: invalid options");
  if (samples.size() < 3) return MakeError(ErrorKind::kInput, "background: need at least 3 frames for a median");
  const cv::Size size = samples.front().size();
  for (const cv::Mat& s : samples) {
    if (s.size() != size || s.type() != CV_8UC3) return MakeError(ErrorKind::kInput, "background: frames differ in size or type");
  }
  // Keep at most max_background_samples, evenly spread.
  std::vector<const cv::Mat*> used;
  const size_t n = std::min<size_t>(samples.size(), options.max_background_samples);
  for (size_t i = 0; i < n; ++i) used.push_back(&samples[n == 1 ? 0 : i * (samples.size() - 1) / (n - 1)]);

  BackgroundModel model;
  model.method = "temporal median";
  model.background_bgr.create(size, CV_8UC3);
  std::vector<uint8_t> values(used.size());
  for (int y = 0; y < size.height; ++y) {
    auto* out = model.background_bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < size.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        for (size_t i = 0; i < used.size(); ++i) values[i] = used[i]->ptr<cv::Vec3b>(y)[x][c];
        std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
        out[x][c] = values[values.size() / 2];
      }
    }
  }
  std::vector<cv::Mat> used_copies;
  for (const cv::Mat* s : used) used_copies.push_back(*s);
  const cv::Vec3f sigma = GlobalNoise(BlurredFloat(model.background_bgr, options.blur_sigma_px), used_copies,
                                      options.blur_sigma_px);
  model.noise_sigma = cv::Mat(size, CV_32FC3, cv::Scalar(sigma[0], sigma[1], sigma[2]));

  // A person who stays in place is absorbed by the median: then most samples show no person-sized blob.
  // One who stays near a place leaves a ghost: pixels that many samples see as foreground.
  const double min_area_px = options.min_person_area * size.area();
  int with_person = 0;
  cv::Mat ghost;
  double ghost_share = 0;
  {
    double blob_area_sum = 0;
    cv::Mat frequency = cv::Mat::zeros(size, CV_16U);
    for (const cv::Mat* s : used) {
      const cv::Mat blob = CleanMask(NoiseDistance(*s, model, options), options, nullptr);
      const int area = cv::countNonZero(blob);
      if (area < min_area_px) continue;
      ++with_person;
      blob_area_sum += area;
      cv::add(frequency, cv::Scalar(1), frequency, blob);
    }
    if (with_person > 0) {
      ghost = frequency >= std::max(3.0, options.ghost_min_frequency * used.size());
      ghost_share = cv::countNonZero(ghost) * with_person / blob_area_sum;
    }
    // A walking person covers each pixel in a few samples; a ghost is a good part of a person's area.
    if (ghost_share <= 0.2) ghost.release();
    else cv::dilate(ghost, ghost, Disk(2 * MorphologyRadius(size)));
  }
  const double moving_fraction = double(with_person) / used.size();
  if (!ghost.empty()) {
    model.ghost = ghost;
    model.warning = fmt::format("the person stays near one place: the temporal median holds their ghost over {:.0f} % "
                             "of a silhouette's area; segmenting there from the median's colours and the scene "
                             "around it (grabCut); pass --background PLATE.png for a better result",
                             100.0 * ghost_share);
  }
  if (moving_fraction < options.min_moving_fraction) {
    model.method = "none";
    model.ghost.release();
    model.warning = fmt::format("the person stays in place (seen against the median in {} of {} sampled frames): "
                             "the temporal median would contain them; segmenting without a background "
                             "(people detector + grabCut); pass --background PLATE.png for a better result",
                             with_person, used.size());
  }
  return model;
}

BackgroundModel AdaptiveBackground() {
  BackgroundModel model;
  model.method = "mog2";
  return model;
}

struct Segmenter::State {
  BackgroundModel model;
  SegmentationOptions options;
  cv::Ptr<cv::BackgroundSubtractorMOG2> mog2;
  cv::Mat previous_mask;  // for the detector-free method and around a ghost; working size
  int previous_people = 0;
  std::unique_ptr<cv::HOGDescriptor> hog;
  BackgroundModel working;  // the model at the working size
  Silhouette SegmentWorking(const cv::Mat& frame_bgr);
  cv::Mat SegmentAroundGhost(const cv::Mat& frame_bgr, int* people);
  bool Detect(const cv::Mat& frame_bgr, const cv::Mat& evidence, cv::Rect* box, int* people);
};

Segmenter::Segmenter(BackgroundModel model, const SegmentationOptions& options) : state_(std::make_unique<State>()) {
  state_->model = std::move(model);
  state_->options = options;
  if (state_->model.method == "mog2") state_->mog2 = cv::createBackgroundSubtractorMOG2(500, 16, true);
}
Segmenter::Segmenter(Segmenter&&) noexcept = default;
Segmenter& Segmenter::operator=(Segmenter&&) noexcept = default;
Segmenter::~Segmenter() = default;
const BackgroundModel& Segmenter::model() const { return state_->model; }

namespace {

// HOG person boxes in the frame (frame pixels), searched on a copy scaled to <= 640 px.
std::vector<cv::Rect> DetectPeople(cv::HOGDescriptor* hog, const cv::Mat& frame_bgr) {
  const double scale = std::min(1.0, 640.0 / std::max(frame_bgr.cols, frame_bgr.rows));
  cv::Mat small;
  cv::resize(frame_bgr, small, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<cv::Rect> found;
  std::vector<double> weights;
  hog->detectMultiScale(small, found, weights, 0, cv::Size(8, 8), cv::Size(16, 16), 1.05, 2);
  std::vector<cv::Rect> boxes;
  for (const cv::Rect& f : found) {
    const cv::Rect box = cv::Rect(cv::Point(f.x / scale, f.y / scale), cv::Size(f.width / scale, f.height / scale)) &
                         cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows);
    if (box.area() > 0) boxes.push_back(box);
  }
  return boxes;
}

// The box with the most `evidence` pixels (CV_8U; empty: the largest box).
bool BestBox(const std::vector<cv::Rect>& boxes, const cv::Mat& evidence, cv::Rect* best) {
  double best_score = 0;
  for (const cv::Rect& box : boxes) {
    const double score = evidence.empty() ? box.area() : cv::countNonZero(evidence(box));
    if (score > best_score) best_score = score, *best = box;
  }
  return best_score > 0;
}

}  // namespace

Silhouette Segmenter::State::SegmentWorking(const cv::Mat& frame_bgr) {
  State& s = *this;
  const SegmentationOptions& o = s.options;
  const double min_area_px = o.min_person_area * frame_bgr.total();
  const int band_px = std::max(3, MorphologyRadius(frame_bgr.size()) * 4);
  Silhouette out;
  int people = 0;
  if (s.working.method == "temporal median" && !s.working.ghost.empty()) {
    cv::Mat mask = SegmentAroundGhost(frame_bgr, &people);
    FinishSilhouette(std::move(mask), people, "temporal median + people detector (ghost)", min_area_px, &out);
    if (!out.found) s.previous_mask.release();
    return out;
  }
  if (s.working.method == "plate" || s.working.method == "temporal median") {
    const cv::Mat distance = NoiseDistance(frame_bgr, s.working, o);
    cv::Mat mask = CleanMask(distance, o, &people);
    if (o.refine && cv::countNonZero(mask) >= min_area_px) {
      const cv::Mat likely = distance > 0.6 * o.weak_threshold;
      const cv::Mat matches = distance < 1.0;
      const cv::Rect roi = PaddedBox(cv::boundingRect(mask), 0.15, frame_bgr.size());
      cv::Mat refined = RunGrabCut(frame_bgr, SeedLabels(mask, likely, matches, band_px), roi, o.refine_max_dimension_px,
                                   o.refine_iterations);
      if (!refined.empty()) {
        cv::morphologyEx(refined, refined, cv::MORPH_OPEN, Disk(MorphologyRadius(frame_bgr.size())));
        refined = LargestBlobFilled(refined);
        // Keep the refinement only when it is a plausible edit of the coarse mask, not a takeover.
        if (MaskIoU(refined, mask) > 0.7) mask = refined;
      }
    }
    FinishSilhouette(std::move(mask), people, s.working.method, min_area_px, &out);
    return out;
  }
  if (s.working.method == "mog2") {
    cv::Mat foreground;
    s.mog2->apply(frame_bgr, foreground);
    cv::Mat distance;
    cv::Mat(foreground == 255).convertTo(distance, CV_32F, (o.strong_threshold + 1) / 255.0);  // shadows (127) dropped
    cv::Mat mask = CleanMask(distance, o, &people);
    FinishSilhouette(std::move(mask), people, "mog2", min_area_px, &out);
    return out;
  }
  // "none": no background. Propagate the previous mask through grabCut; detect afresh when lost.
  cv::Mat mask;
  if (!s.previous_mask.empty() && cv::countNonZero(s.previous_mask) >= min_area_px) {
    const cv::Rect roi = PaddedBox(cv::boundingRect(s.previous_mask), 0.2, frame_bgr.size());
    mask = RunGrabCut(frame_bgr, SeedLabels(s.previous_mask, {}, {}, band_px * 2), roi, o.refine_max_dimension_px,
                      o.refine_iterations);
    people = 1;
  }
  if (mask.empty() || cv::countNonZero(mask) < min_area_px) {
    cv::Rect box;
    if (s.Detect(frame_bgr, {}, &box, &people)) {
      cv::Mat labels(frame_bgr.size(), CV_8U, cv::Scalar(cv::GC_BGD));
      labels(box).setTo(cv::GC_PR_FGD);
      // The central column of an upright person's box is almost surely the person.
      const cv::Rect core(box.x + box.width * 2 / 5, box.y + box.height / 5, std::max(1, box.width / 5), box.height * 3 / 5);
      labels(core & cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows)).setTo(cv::GC_FGD);
      mask = RunGrabCut(frame_bgr, labels, PaddedBox(box, 0.15, frame_bgr.size()), o.refine_max_dimension_px,
                        o.refine_iterations + 2);
    }
  }
  if (!mask.empty()) {
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, Disk(MorphologyRadius(frame_bgr.size())));
    mask = LargestBlobFilled(mask);
  } else {
    mask = cv::Mat::zeros(frame_bgr.size(), CV_8U);
  }
  s.previous_mask = mask;
  FinishSilhouette(std::move(mask), people, "none (people detector + grabCut)", min_area_px, &out);
  return out;
}


bool Segmenter::State::Detect(const cv::Mat& frame_bgr, const cv::Mat& evidence, cv::Rect* box, int* people) {
  if (!hog) {
    hog = std::make_unique<cv::HOGDescriptor>();
    hog->setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
  }
  const std::vector<cv::Rect> boxes = DetectPeople(hog.get(), frame_bgr);
  *people = static_cast<int>(boxes.size());
  return BestBox(boxes, evidence, box);
}

// Outside the ghost the background is known: the noise-calibrated distance finds the person's limbs there
// (strong blobs, and weak ones attached to the person, whose trunk may be hidden in the ghost), and
// grabCut may add to them but not remove them. Inside it the person is looked for where they were in the
// previous frame (or where the people detector puts them, or else where the frame matches the median
// where it shows the person, and where the scene next to the ghost differs), and grabCut's colour models,
// learned from the sure person and sure scene around, label the ghost's pixels.
cv::Mat Segmenter::State::SegmentAroundGhost(const cv::Mat& frame_bgr, int* people) {
  const SegmentationOptions& o = options;
  const cv::Mat& ghost = working.ghost;
  const int r = MorphologyRadius(frame_bgr.size());
  cv::Mat distance = NoiseDistance(frame_bgr, working, o);
  // The median holds the person in the ghost (the model dilated it by 2r; eroding by 2r takes about that
  // back), so a ghost pixel that matches the median most likely shows the person now too; one that differs
  // shows the scene the person uncovered or another part of them, and is left to grabCut. At the ghost's
  // rim the median may be scene; grabCut's colour models decide there. (Tried: only the pixels covered in
  // more than half the samples, where the median surely shows the person; Pose2Sim cam01's 2D mean error
  // went 6.0 -> 10 %.)
  cv::Mat as_median;
  cv::erode(ghost, as_median, Disk(2 * r));
  as_median &= distance < o.weak_threshold;
  cv::morphologyEx(as_median, as_median, cv::MORPH_OPEN, Disk(r));
  distance.setTo(0, ghost);
  cv::Mat weak = distance > o.weak_threshold;
  cv::morphologyEx(weak, weak, cv::MORPH_OPEN, Disk(r));
  const cv::Mat outside = BlobsTouching(weak, distance > o.strong_threshold);

  cv::Mat region = cv::Mat::zeros(frame_bgr.size(), CV_8U), sure = cv::Mat::zeros(frame_bgr.size(), CV_8U);
  if (!previous_mask.empty()) {
    const cv::Rect box = cv::boundingRect(previous_mask);
    const int reach = std::max(2, static_cast<int>(0.06 * box.height));
    cv::dilate(previous_mask, region, Disk(reach));
    cv::erode(previous_mask, sure, Disk(reach));
    // Surely the person only inside the ghost, or where the scene differs strongly: else a faint scene
    // change the mask once took (a floor patch by the feet) would hold itself for good.
    sure &= ghost | (distance > o.strong_threshold);
    *people = previous_people;
  } else {
    // The person is where the ghost is (someone standing still elsewhere is part of the median).
    cv::Rect box;
    if (Detect(frame_bgr, ghost, &box, people)) {
      region(box).setTo(255);
      region &= ghost;
      // The central column of an upright person's box is almost surely the person.
      const cv::Rect core(box.x + box.width * 2 / 5, box.y + box.height / 5, std::max(1, box.width / 5), box.height * 3 / 5);
      sure(core & cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows)).setTo(255);
      sure &= ghost;
    } else {
      // No detection on the ghost: the person is what matches the median in it, and what differs
      // strongly from the scene next to it.
      cv::Mat next_to_ghost;
      cv::dilate(ghost, next_to_ghost, Disk(r));  // `outside` excludes the ghost: look one radius out
      region = as_median | BlobsTouching(outside, next_to_ghost);
      *people = 1;
    }
  }
  region |= as_median;
  // Scene pixels the person's limbs reach out into, connected to what is surely or most likely the
  // person. Weak ones count too: the trunk that would seed them with a plate is hidden in the ghost.
  // Not the previous mask itself: a weak blob it once took would anchor itself frame after frame.
  cv::Mat anchor = (region & (ghost | outside)) | sure;
  cv::dilate(anchor, anchor, Disk(r));
  const cv::Mat limbs = BlobsTouching(weak, anchor);
  cv::Mat labels(frame_bgr.size(), CV_8U, cv::Scalar(cv::GC_BGD));
  labels.setTo(cv::GC_PR_BGD, ghost | (distance >= 1.0));
  labels.setTo(cv::GC_PR_FGD, (ghost & region) | limbs);
  cv::Mat inner_limbs;
  cv::erode(limbs, inner_limbs, Disk(2 * r));
  labels.setTo(cv::GC_FGD, sure | (inner_limbs & (distance > o.strong_threshold)));
  const cv::Rect roi = PaddedBox(cv::boundingRect(region | limbs), 0.1, frame_bgr.size());
  cv::Mat mask = RunGrabCut(frame_bgr, labels, roi, o.refine_max_dimension_px, o.refine_iterations + 1);
  // Outside the ghost the background is known, and the noise-calibrated distance is as trustworthy as
  // with a plate: grabCut, whose colour models cannot tell low-contrast trousers from the floor, may
  // add to it but not take it away.
  if (mask.empty()) mask = region & ghost;
  mask |= limbs;
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, Disk(r));
  mask = LargestBlobFilled(mask);
  previous_mask = mask;
  previous_people = std::max(1, *people);
  return mask;
}

Silhouette Segmenter::Segment(const cv::Mat& frame_bgr) {
  State& s = *state_;
  const double scale = std::min(1.0, double(s.options.max_working_dimension_px) / std::max(frame_bgr.cols, frame_bgr.rows));
  if (scale >= 1) {
    if (s.working.method.empty()) s.working = s.model;
    return s.SegmentWorking(frame_bgr);
  }
  cv::Mat small;
  cv::resize(frame_bgr, small, cv::Size(), scale, scale, cv::INTER_AREA);
  if (s.working.method.empty()) {
    // The model at the working size; the noise level measured at full size is kept (a slight
    // overestimate after downscaling: conservative thresholds).
    s.working = s.model;
    if (!s.model.background_bgr.empty()) {
      if (s.model.background_bgr.size() != frame_bgr.size()) {
        Silhouette none;
        none.mask = cv::Mat::zeros(frame_bgr.size(), CV_8U);
        return none;
      }
      cv::resize(s.model.background_bgr, s.working.background_bgr, small.size(), 0, 0, cv::INTER_AREA);
      cv::resize(s.model.noise_sigma, s.working.noise_sigma, small.size(), 0, 0, cv::INTER_NEAREST);
      if (!s.model.ghost.empty()) cv::resize(s.model.ghost, s.working.ghost, small.size(), 0, 0, cv::INTER_NEAREST);
    }
  }
  Silhouette out = s.SegmentWorking(small);
  if (!out.mask.empty()) {
    cv::Mat full;
    cv::resize(out.mask, full, frame_bgr.size(), 0, 0, cv::INTER_LINEAR);
    out.mask = full > 127;
  }
  if (out.found) out.box = cv::boundingRect(out.mask);
  return out;
}

}  // namespace vid2rig
