#include "converter/contour.h"

#include <algorithm>
#include <array>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace vid2rig {
namespace {

TEST(FreemanChainCode, SquareHasFourRunsOfOneDirectionEach) {
  cv::Mat mask = cv::Mat::zeros(50, 50, CV_8U);
  cv::rectangle(mask, cv::Rect(10, 20, 11, 11), 255, cv::FILLED);  // 11 x 11 pixels: sides of 10 steps
  const Contour contour = OuterContour(mask, 1.0).value();
  ASSERT_EQ(contour.boundary.size(), 40u);
  EXPECT_EQ(contour.chain.directions.size(), 40u);
  std::array<int, 8> counts{};
  for (uint8_t d : contour.chain.directions) ++counts[d];
  // Axis steps only, 10 each way: right 0, up 2, left 4, down 6.
  EXPECT_EQ(counts, (std::array<int, 8>{10, 0, 10, 0, 10, 0, 10, 0}));
  EXPECT_EQ(DecodeChainCode(contour.chain), contour.boundary);
  // The polyline of a square is its 4 corners.
  ASSERT_EQ(contour.polyline.size(), 4u);
  for (const cv::Point corner : {cv::Point(10, 20), cv::Point(20, 20), cv::Point(20, 30), cv::Point(10, 30)}) {
    EXPECT_NE(std::find(contour.polyline.begin(), contour.polyline.end(), corner), contour.polyline.end()) << corner;
  }
}

TEST(FreemanChainCode, DirectionConventionIsCounterClockwiseOnScreen) {
  // 0 = +x, 2 = up (-y in the image), 4 = -x, 6 = down.
  const std::vector<cv::Point> path = {{5, 5}, {6, 5}, {7, 4}, {7, 3}, {6, 2}, {5, 2}, {4, 3}, {4, 4}};
  const ChainCode code = FreemanChainCode(path);
  EXPECT_EQ(code.start, cv::Point(5, 5));
  EXPECT_EQ(code.directions, (std::vector<uint8_t>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(DecodeChainCode(code), path);
}

TEST(FreemanChainCode, CircleRoundTripsAndUsesAllDirections) {
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8U);
  cv::circle(mask, cv::Point(100, 90), 60, 255, cv::FILLED);
  const Contour contour = OuterContour(mask, 2.0).value();
  EXPECT_EQ(contour.chain.directions.size(), contour.boundary.size());
  EXPECT_EQ(DecodeChainCode(contour.chain), contour.boundary);
  std::array<int, 8> counts{};
  for (uint8_t d : contour.chain.directions) ++counts[d];
  for (int d = 0; d < 8; ++d) EXPECT_GT(counts[d], 10) << d;
  // Length: axis steps count 1, diagonals sqrt 2; a digital circle's perimeter is close to 2 pi r.
  const double length = counts[0] + counts[2] + counts[4] + counts[6] + std::sqrt(2.0) * (counts[1] + counts[3] + counts[5] + counts[7]);
  EXPECT_NEAR(length, 2 * M_PI * 60, 0.08 * 2 * M_PI * 60);
  // The polyline stays within its tolerance of the circle and needs far fewer points.
  EXPECT_LT(contour.polyline.size(), contour.boundary.size() / 5);
  EXPECT_GT(contour.polyline.size(), 10u);
  for (const cv::Point& p : contour.polyline) EXPECT_NEAR(cv::norm(cv::Point2d(p) - cv::Point2d(100, 90)), 60, 2.5);
}

TEST(OuterContour, FollowsTheLargestBlobAndRejectsAnEmptyMask) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8U);
  cv::rectangle(mask, cv::Rect(5, 5, 4, 4), 255, cv::FILLED);
  cv::rectangle(mask, cv::Rect(40, 30, 30, 50), 255, cv::FILLED);
  const Contour contour = OuterContour(mask, 1.0).value();
  EXPECT_EQ(cv::boundingRect(contour.boundary), cv::Rect(40, 30, 30, 50));
  EXPECT_EQ(OuterContour(cv::Mat::zeros(10, 10, CV_8U), 1.0).error().kind, ErrorKind::kNoPerson);
}

TEST(PolylineCrossingsAtY, FindsTheLimbEdgesOfATwoLeggedShape) {
  // An upside-down U: two legs joined at the top.
  const std::vector<cv::Point> shape = {{0, 0}, {30, 0}, {30, 40}, {20, 40}, {20, 10}, {10, 10}, {10, 40}, {0, 40}};
  EXPECT_EQ(PolylineCrossingsAtY(shape, 25), (std::vector<double>{0, 10, 20, 30}));
  EXPECT_EQ(PolylineCrossingsAtY(shape, 5), (std::vector<double>{0, 30}));
  EXPECT_TRUE(PolylineCrossingsAtY(shape, 50).empty());
}

}  // namespace
}  // namespace vid2rig
