#include "converter/contour.h"

#include <algorithm>
#include <cassert>
#include <cstdlib>

#include <opencv2/imgproc.hpp>

namespace vid2rig {
namespace {

int DirectionOf(cv::Point step) {
  for (int d = 0; d < 8; ++d) {
    if (kFreemanStep[d] == step) return d;
  }
  return -1;
}

}  // namespace

ChainCode FreemanChainCode(const std::vector<cv::Point>& closed_boundary) {
  ChainCode code;
  if (closed_boundary.empty()) return code;
  std::vector<cv::Point> points = closed_boundary;
  if (points.size() > 1 && points.front() == points.back()) points.pop_back();
  code.start = points.front();
  if (points.size() == 1) return code;
  code.directions.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const int d = DirectionOf(points[(i + 1) % points.size()] - points[i]);
    assert(d >= 0 && "boundary points must be 8-neighbours");
    if (d >= 0) code.directions.push_back(static_cast<uint8_t>(d));
  }
  return code;
}

std::vector<cv::Point> DecodeChainCode(const ChainCode& code) {
  std::vector<cv::Point> points{code.start};
  if (code.directions.empty()) return points;
  points.reserve(code.directions.size());
  for (size_t i = 0; i + 1 < code.directions.size(); ++i) points.push_back(points.back() + kFreemanStep[code.directions[i] & 7]);
  return points;
}

Expected<Contour> OuterContour(const cv::Mat& mask, double polyline_tolerance_px) {
  if (mask.empty() || mask.type() != CV_8UC1) return MakeError(ErrorKind::kInternal, "contour: mask must be CV_8UC1");
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return MakeError(ErrorKind::kNoPerson, "contour: the silhouette is empty");
  const auto largest = std::max_element(contours.begin(), contours.end(), [](const auto& a, const auto& b) {
    return cv::contourArea(a) < cv::contourArea(b) || (cv::contourArea(a) == cv::contourArea(b) && a.size() < b.size());
  });
  Contour contour;
  contour.boundary = std::move(*largest);
  contour.chain = FreemanChainCode(contour.boundary);
  cv::approxPolyDP(contour.boundary, contour.polyline, std::max(0.0, polyline_tolerance_px), /*closed=*/true);
  return contour;
}

std::vector<double> PolylineCrossingsAtY(const std::vector<cv::Point>& polyline, double y) {
  std::vector<double> xs;
  const size_t n = polyline.size();
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2d a = polyline[i], b = polyline[(i + 1) % n];
    // Half-open rule so a vertex on the line counts once.
    if ((a.y <= y && b.y > y) || (b.y <= y && a.y > y)) xs.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
  }
  std::sort(xs.begin(), xs.end());
  return xs;
}

}  // namespace vid2rig
