#include "converter/facing.h"

#include <algorithm>
#include <cmath>
#include <mutex>

#include <fmt/core.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

namespace vid2rig {
namespace {

#ifndef VID2RIG_OPENCV_DATA_DIR
#define VID2RIG_OPENCV_DATA_DIR "/usr/share/opencv4"
#endif

// Loaded once; empty (and the cue skipped) when opencv-data is not installed.
cv::CascadeClassifier* FaceCascade() {
  static std::once_flag once;
  static cv::CascadeClassifier cascade;
  std::call_once(once, [] {
    try {
      cascade.load(std::string(VID2RIG_OPENCV_DATA_DIR) + "/haarcascades/haarcascade_frontalface_default.xml");
    } catch (const cv::Exception&) {
    }
  });
  return cascade.empty() ? nullptr : &cascade;
}

bool FrontalFaceIn(const cv::Mat& frame_bgr, const cv::Rect& head) {
  cv::CascadeClassifier* cascade = FaceCascade();
  if (!cascade) return false;
  // Search a margin around the head, scaled so the head is ~120 px (the cascade's window is 24 px).
  const int margin = head.width / 3;
  const cv::Rect search = cv::Rect(head.x - margin, head.y - margin, head.width + 2 * margin, head.height + 2 * margin) &
                          cv::Rect(0, 0, frame_bgr.cols, frame_bgr.rows);
  if (search.area() == 0) return false;
  cv::Mat gray;
  cv::cvtColor(frame_bgr(search), gray, cv::COLOR_BGR2GRAY);
  const double scale = 120.0 / std::max(1, head.width);
  cv::resize(gray, gray, cv::Size(), scale, scale, scale > 1 ? cv::INTER_LINEAR : cv::INTER_AREA);
  cv::equalizeHist(gray, gray);
  std::vector<cv::Rect> faces;
  const int min_face = std::max(24, static_cast<int>(0.4 * head.width * scale));
  cascade->detectMultiScale(gray, faces, 1.1, 4, 0, cv::Size(min_face, min_face));
  return !faces.empty();
}

}  // namespace

cv::Rect HeadRegion(const Pose2D& joints, const cv::Size& frame_size) {
  const cv::Point2f head = joints.joint_in_image_px[body::kHead], neck = joints.joint_in_image_px[body::kNeck];
  // Head centre to neck is 0.091 H and the head is 0.13 H tall: a half-size of 0.75 x that distance.
  const double half = 0.75 * cv::norm(head - neck);
  if (!(half >= 2)) return {};
  const cv::Rect box(static_cast<int>(std::lround(head.x - half)), static_cast<int>(std::lround(head.y - half)),
                     static_cast<int>(std::lround(2 * half)), static_cast<int>(std::lround(2 * half)));
  return box & cv::Rect(0, 0, frame_size.width, frame_size.height);
}

HeadColours MeasureHeadColours(const cv::Mat& head_bgr) {
  HeadColours colours;
  if (head_bgr.empty()) return colours;
  cv::Mat ycrcb;
  cv::cvtColor(head_bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  // The core: an ellipse over the middle of the crop, where a face would be.
  cv::Mat core = cv::Mat::zeros(head_bgr.size(), CV_8U);
  cv::ellipse(core, cv::Point(head_bgr.cols / 2, head_bgr.rows / 2), cv::Size(head_bgr.cols * 3 / 10, head_bgr.rows * 7 / 20),
              0, 0, 360, 255, cv::FILLED);
  int total = 0, skin = 0, hair = 0;
  for (int y = 0; y < ycrcb.rows; ++y) {
    const auto* p = ycrcb.ptr<cv::Vec3b>(y);
    const uint8_t* in_core = core.ptr<uint8_t>(y);
    for (int x = 0; x < ycrcb.cols; ++x) {
      if (!in_core[x]) continue;
      ++total;
      const int luma = p[x][0], cr = p[x][1], cb = p[x][2];
      // Skin box of Chai & Ngan (1999), with a floor on brightness so dark hair is not skin.
      if (luma > 60 && cr >= 135 && cr <= 180 && cb >= 85 && cb <= 135) {
        ++skin;
      } else if (luma < 90 && cb <= 136 && cr >= 120) {
        // Hair is dark and neutral or warm (black, brown); a dark saturated colour is a cap or a hood and
        // says nothing about facing (Pose2Sim cam01's blue cap read as the back of a head).
        ++hair;
      }
    }
  }
  if (total > 0) {
    colours.skin = double(skin) / total;
    colours.hair = double(hair) / total;
  }
  return colours;
}

FacingEvidence DetectFacing(const cv::Mat& frame_bgr, const Pose2D& joints, const FacingOptions& options) {
  FacingEvidence evidence;
  const cv::Rect head = HeadRegion(joints, frame_bgr.size());
  if (frame_bgr.empty() || head.width < 6 || head.height < 6) {
    evidence.cue = "the head region is too small or outside the frame";
    return evidence;
  }
  if (options.use_face_detector && FrontalFaceIn(frame_bgr, head)) {
    evidence.facing = Facing::kFront;
    evidence.decided = true;
    evidence.score = 1;
    evidence.cue = "a frontal face (Haar cascade)";
    return evidence;
  }
  const HeadColours colours = MeasureHeadColours(frame_bgr(head));
  evidence.score = colours.skin;
  if (colours.skin >= options.front_min_skin) {
    evidence.facing = Facing::kFront;
    evidence.decided = true;
    evidence.cue = fmt::format("skin in the face area ({:.0f} % of the head core)", 100 * colours.skin);
  } else if (colours.skin <= options.back_max_skin && colours.hair >= options.back_min_hair) {
    evidence.facing = Facing::kBack;
    evidence.decided = true;
    evidence.cue = fmt::format("hair over the head core ({:.0f} %, skin {:.0f} %)", 100 * colours.hair, 100 * colours.skin);
  } else {
    evidence.cue = fmt::format("no face found and the head colours are ambiguous (skin {:.0f} %, hair {:.0f} %)",
                               100 * colours.skin, 100 * colours.hair);
  }
  return evidence;
}

}  // namespace vid2rig
