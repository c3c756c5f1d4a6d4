// converter/contour.h — the silhouette's outer boundary as a Freeman chain code and a fitted polyline.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "skeleton/status.h"

namespace vid2rig {

// 8-connected Freeman chain code. Direction d is the step (kFreemanStep[d]) from one boundary pixel to
// the next, in image pixels (x right, y DOWN): 0 = +x, then counter-clockwise as seen on screen, so
// 2 = up (-y), 4 = -x, 6 = down (+y); odd codes are the diagonals between them (1 = up-right).
struct ChainCode {
  cv::Point start;
  std::vector<uint8_t> directions;
};
inline const cv::Point kFreemanStep[8] = {{1, 0}, {1, -1}, {0, -1}, {-1, -1}, {-1, 0}, {-1, 1}, {0, 1}, {1, 1}};

// The code of a closed 8-connected boundary (consecutive points, and last to first, are 8-neighbours;
// a repeated closing point is ignored). Decode(Encode(b)) == b.
ChainCode FreemanChainCode(const std::vector<cv::Point>& closed_boundary);
// The boundary points of a code, starting at code.start (the closing step back to start is not repeated).
std::vector<cv::Point> DecodeChainCode(const ChainCode& code);

struct Contour {
  std::vector<cv::Point> boundary;  // every outer boundary pixel, in findContours' order
  ChainCode chain;
  std::vector<cv::Point> polyline;  // closed Douglas-Peucker fit of the boundary
};

// Outer boundary of the largest 8-connected blob of a CV_8U mask (non-zero = person). kNoPerson when
// the mask is empty.
Expected<Contour> OuterContour(const cv::Mat& mask, double polyline_tolerance_px);

// Where the closed polyline crosses the horizontal line y (x values, sorted): the paper's "contour
// intersections at a proportion height".
std::vector<double> PolylineCrossingsAtY(const std::vector<cv::Point>& polyline, double y);

}  // namespace vid2rig
