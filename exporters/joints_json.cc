#include "exporters/joints_json.h"

#include <cmath>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/positions_to_rotations.h"

namespace vid2rig {
namespace {

using nlohmann::json;

// Rounds to 0.01 mm / 0.001 px: plenty for the data and keeps files small.
double Round(double value, double step) { return std::round(value / step) * step; }

}  // namespace

Status WriteJointsJson(const Take& take, const ExportOptions& /*options*/, std::ostream& out) {
  if (auto status = take.Validate(); !status) return status;
  const Skeleton& skeleton = take.skeleton;
  const int joints = skeleton.JointCount();
  const bool body_model = body::IsBodyModel(skeleton);
  json doc;
  doc["format"] = "vid2rig-joints";
  doc["version"] = 1;
  doc["fps"] = take.animation.fps;
  doc["width"] = take.image ? take.image->width_px : 0;
  doc["height"] = take.image ? take.image->height_px : 0;
  doc["subject_height_m"] = take.subject_height_m;
  json names = json::array();
  for (int j = 0; j < joints; ++j) names.push_back(body_model ? std::string(body::kFileNames[j]) : skeleton.names[j]);
  doc["joints"] = std::move(names);
  if (!body_model) doc["parents"] = skeleton.parents;

  const std::vector<glm::vec3> world = AllJointPositions(skeleton, take.animation);
  json frames = json::array();
  for (int f = 0; f < take.animation.frame_count; ++f) {
    json frame;
    json world_json = json::array(), image_json = json::array(), confidence_json = json::array();
    for (int j = 0; j < joints; ++j) {
      const size_t k = static_cast<size_t>(f) * joints + j;
      world_json.push_back({Round(world[k].x, 1e-5), Round(world[k].y, 1e-5), Round(world[k].z, 1e-5)});
      if (take.image) {
        image_json.push_back({Round(take.image->joints_in_image_px[k].x, 1e-3),
                              Round(take.image->joints_in_image_px[k].y, 1e-3)});
        confidence_json.push_back(Round(take.image->confidence[k], 1e-3));
      } else {
        confidence_json.push_back(1.0);
      }
    }
    if (take.image) frame["image"] = std::move(image_json);
    frame["world"] = std::move(world_json);
    frame["confidence"] = std::move(confidence_json);
    frames.push_back(std::move(frame));
  }
  doc["frames"] = std::move(frames);
  out << doc.dump() << '\n';
  if (!out) return MakeError(ErrorKind::kOutput, "joints file: write failed");
  return {};
}

namespace {

// A number field within [low, high], or `fallback` when absent; nullopt when present but not such a number.
std::optional<double> NumberField(const json& doc, const char* key, double low, double high, double fallback) {
  if (!doc.contains(key)) return fallback;
  const json& v = doc[key];
  if (!v.is_number() || !(v.get<double>() >= low && v.get<double>() <= high)) return std::nullopt;
  return v.get<double>();
}

// Parses and checks the document; appends defects. Returns the parsed document (null on parse error).
json ParseAndCheck(std::istream& in, std::vector<std::string>* defects) {
  json doc = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) {
    defects->push_back("not valid JSON");
    return json();
  }
  if (!doc.is_object() || !doc.contains("format") || !doc["format"].is_string() ||
      doc["format"].get<std::string>() != "vid2rig-joints") {
    defects->push_back("\"format\" is not \"vid2rig-joints\"");
    return json();
  }
  if (!doc.contains("version") || !doc["version"].is_number_integer() || doc["version"] != 1) {
    defects->push_back("unsupported \"version\" (expected 1)");
  }
  if (!doc.contains("fps") || !NumberField(doc, "fps", 0.01, 100000, 0)) {
    defects->push_back("\"fps\" must be a number in 0.01..100000");
  }
  if (!NumberField(doc, "subject_height_m", 0, 3, 0)) defects->push_back("\"subject_height_m\" must be 0..3 metres");
  if (!NumberField(doc, "width", 0, 100000, 0) || !NumberField(doc, "height", 0, 100000, 0)) {
    defects->push_back("\"width\" and \"height\" must be 0..100000 pixels");
  }
  if (!doc.contains("joints") || !doc["joints"].is_array() || doc["joints"].empty()) {
    defects->push_back("\"joints\" must be a non-empty array of names");
    return doc;
  }
  const size_t joints = doc["joints"].size();
  if (!doc.contains("frames") || !doc["frames"].is_array()) {
    defects->push_back("\"frames\" must be an array");
    return doc;
  }
  const auto check_points = [&](const json& frame, const char* key, size_t dims, size_t f) {
    if (!frame.contains(key)) return;
    const json& points = frame[key];
    if (!points.is_array() || points.size() != joints) {
      defects->push_back(fmt::format("frame {}: \"{}\" has {} entries, expected {}", f, key,
                                     points.is_array() ? points.size() : 0, joints));
      return;
    }
    for (size_t j = 0; j < joints; ++j) {
      const json& p = points[j];
      bool ok = dims == 1 ? p.is_number() : (p.is_array() && p.size() == dims);
      if (ok && dims > 1) {
        for (const json& v : p) ok = ok && v.is_number() && std::isfinite(v.get<double>());
      }
      if (ok && dims == 1) ok = std::isfinite(p.get<double>()) && p.get<double>() >= 0 && p.get<double>() <= 1;
      if (!ok) {
        defects->push_back(fmt::format("frame {}: \"{}\" of joint {} is not valid", f, key, j));
        return;
      }
    }
  };
  for (size_t f = 0; f < doc["frames"].size(); ++f) {
    const json& frame = doc["frames"][f];
    if (!frame.is_object() || !frame.contains("world")) {
      defects->push_back(fmt::format("frame {}: no \"world\" positions", f));
      continue;
    }
    check_points(frame, "world", 3, f);
    check_points(frame, "image", 2, f);
    check_points(frame, "confidence", 1, f);
  }
  return doc;
}

}  // namespace



namespace {

// The take of a document ParseAndCheck passed: the contract's 16 names in order, and a body the solver
// can fit.
Expected<Take> TakeFromDocument(const json& doc) {
  const json& names = doc["joints"];
  if (names.size() != body::kJointCount) {
    return MakeError(ErrorKind::kInput, "joints file: only the 16-joint body model can be converted back to a rig");
  }
  for (int j = 0; j < body::kJointCount; ++j) {
    if (!names[j].is_string() || names[j].get<std::string>() != body::kFileNames[j]) {
      return MakeError(ErrorKind::kInput, fmt::format("joints file: joint {} should be '{}'", j, body::kFileNames[j]));
    }
  }
  const json& frames = doc["frames"];
  if (frames.empty()) return MakeError(ErrorKind::kInput, "joints file: no frames");
  Take take;
  take.subject_height_m = *NumberField(doc, "subject_height_m", 0, 3, 0);
  std::vector<glm::vec3> joints_in_world_m;
  joints_in_world_m.reserve(frames.size() * body::kJointCount);
  const bool has_image = frames[0].contains("image");
  ImageTrack image;
  image.width_px = static_cast<int>(*NumberField(doc, "width", 0, 100000, 0));
  image.height_px = static_cast<int>(*NumberField(doc, "height", 0, 100000, 0));
  for (const json& frame : frames) {
    for (int j = 0; j < body::kJointCount; ++j) {
      const json& w = frame["world"][j];
      joints_in_world_m.emplace_back(w[0].get<float>(), w[1].get<float>(), w[2].get<float>());
      if (has_image) {
        if (!frame.contains("image")) return MakeError(ErrorKind::kInput, "joints file: some frames lack \"image\"");
        const json& p = frame["image"][j];
        image.joints_in_image_px.emplace_back(p[0].get<float>(), p[1].get<float>());
        image.confidence.push_back(frame.contains("confidence") ? frame["confidence"][j].get<float>() : 1.0f);
      }
    }
  }
  const double height = take.subject_height_m > 0 ? take.subject_height_m : 1.75;
  take.skeleton = body::FitSkeleton(joints_in_world_m, height);
  PositionsToRotationsJob job;
  job.skeleton = &take.skeleton;
  job.joints_in_world_m = joints_in_world_m;
  job.fps = doc["fps"].get<double>();
  job.output = &take.animation;
  if (auto status = job.Run(); !status) return std::unexpected(status.error());
  if (has_image) take.image = std::move(image);
  // A take a reader accepts must be one every writer can write.
  if (auto status = take.Validate(); !status) return std::unexpected(status.error());
  return take;
}

}  // namespace

Expected<Take> ReadJointsJson(std::istream& in, const ImportOptions& /*options*/) {
  std::vector<std::string> defects;
  const json doc = ParseAndCheck(in, &defects);
  if (!defects.empty()) return MakeError(ErrorKind::kInput, "joints file: " + defects.front());
  return TakeFromDocument(doc);
}

std::vector<std::string> ValidateJointsJson(std::istream& in, const ImportOptions&) {
  std::vector<std::string> defects;
  const json doc = ParseAndCheck(in, &defects);
  if (defects.empty()) {
    // The contract's joint names and order, and a body the reader can fit: what it refuses is a defect.
    if (Expected<Take> take = TakeFromDocument(doc); !take) defects.push_back(take.error().message);
  }
  return defects;
}

}  // namespace vid2rig
