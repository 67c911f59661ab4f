// keypoints/2d.json and the overlay images.
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/keypoints/hand_detector.h"

namespace handrig {
namespace {

using nlohmann::json;

json RoiToJson(const HandRoi& r) {
  return {{"center", {r.center.x(), r.center.y()}}, {"size", r.size}, {"rotation", r.rotation}};
}

HandRoi RoiFromJson(const json& j) {
  HandRoi r;
  r.center =
      Eigen::Vector2d(j.at("center").at(0).get<double>(), j.at("center").at(1).get<double>());
  r.size = j.at("size").get<double>();
  r.rotation = j.at("rotation").get<double>();
  return r;
}

json HandToJson(const HandDetection& h) {
  json points = json::array(), confidence = json::array(), z = json::array();
  for (int i = 0; i < kNumHandJoints; ++i) {
    points.push_back({h.points[i].x(), h.points[i].y()});
    confidence.push_back(h.confidence[i]);
    z.push_back(h.z[i]);
  }
  return {{"points", points},
          {"confidence", confidence},
          {"z", z},
          {"presence", h.presence},
          {"handedness", EnumToString(h.handedness)},
          {"handedness_score", h.handedness_score},
          {"handedness_raw", h.handedness_raw},
          {"palm_score", h.palm_score},
          {"roi", RoiToJson(h.roi)},
          {"palm_roi", RoiToJson(h.palm_roi)},
          {"tracked", h.tracked}};
}

HandDetection HandFromJson(const json& j) {
  HandDetection h;
  const json& points = j.at("points");
  if (points.size() != kNumHandJoints || j.at("confidence").size() != kNumHandJoints)
    throw Error("a hand in keypoints/2d.json does not have 21 points");
  for (int i = 0; i < kNumHandJoints; ++i) {
    h.points[i] = Eigen::Vector2d(points[i].at(0).get<double>(), points[i].at(1).get<double>());
    h.confidence[i] = j.at("confidence")[i].get<double>();
    h.z[i] = j.contains("z") ? j.at("z").at(i).get<double>() : 0.0;
  }
  h.presence = j.at("presence").get<double>();
  if (!EnumFromString(j.at("handedness").get<std::string>(), &h.handedness))
    throw Error("keypoints/2d.json: handedness must be left or right");
  h.handedness_score = j.at("handedness_score").get<double>();
  h.handedness_raw = j.value("handedness_raw", 0.0);
  h.palm_score = j.value("palm_score", 0.0);
  h.roi = RoiFromJson(j.at("roi"));
  if (j.contains("palm_roi")) h.palm_roi = RoiFromJson(j.at("palm_roi"));
  h.tracked = j.value("tracked", false);
  return h;
}

json JointNames() {
  json names = json::array();
  for (int j = 0; j < kNumHandJoints; ++j) names.push_back(HandJointName(j));
  return names;
}

}  // namespace

json ToJson(const std::vector<ImageHands>& images) {
  json out = {
      {"format", "handrig.keypoints2d"},
      {"version", 1},
      {"pixel_convention", "image pixels, x right, y down, top-left pixel centre at (0.5, 0.5)"},
      {"joint_names", JointNames()}};
  json list = json::array();
  for (const ImageHands& image : images) {
    json hands = json::array();
    for (const HandDetection& h : image.hands) hands.push_back(HandToJson(h));
    list.push_back(
        {{"name", image.name}, {"width", image.width}, {"height", image.height}, {"hands", hands}});
  }
  out["images"] = list;
  return out;
}

std::vector<ImageHands> ImageHandsFromJson(const json& j) {
  try {
    if (j.at("format").get<std::string>() != "handrig.keypoints2d")
      throw Error("not a handrig keypoints2d document");
    std::vector<ImageHands> images;
    for (const json& i : j.at("images")) {
      ImageHands image;
      image.name = i.at("name").get<std::string>();
      image.width = i.at("width").get<int>();
      image.height = i.at("height").get<int>();
      for (const json& h : i.at("hands")) image.hands.push_back(HandFromJson(h));
      images.push_back(std::move(image));
    }
    return images;
  } catch (const json::exception& e) {
    throw Error("keypoints/2d.json is malformed", e.what(), "re-run the keypoints2d stage");
  }
}

cv::Rect HandAndWristBox(const HandDetection& hand, double forearm_share) {
  const Eigen::Vector2d wrist = hand.points[kWristJoint];
  const Eigen::Vector2d forearm = wrist + forearm_share * (wrist - hand.points[DigitJoint(2, 0)]);
  std::vector<cv::Point2f> points;
  for (const Eigen::Vector2d& p : hand.points)
    points.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  points.emplace_back(static_cast<float>(forearm.x()), static_cast<float>(forearm.y()));
  return cv::boundingRect(points);
}

cv::Mat DrawOverlay(const cv::Mat& bgr_image, const std::vector<HandDetection>& hands) {
  cv::Mat out = bgr_image.clone();
  const double scale = std::max(1.0, std::max(out.cols, out.rows) / 1000.0);
  const int thick = static_cast<int>(std::lround(2 * scale));
  auto pt = [](const Eigen::Vector2d& p) {  // continuous -> OpenCV pixel coordinates
    return cv::Point2d(p.x() - 0.5, p.y() - 0.5);
  };
  // Finger colours: thumb, index, middle, ring, pinky (BGR).
  const cv::Scalar finger[5] = {
      {0, 140, 255}, {0, 220, 0}, {255, 160, 0}, {220, 0, 220}, {0, 220, 220}};
  for (const HandDetection& h : hands) {
    // ROI square.
    const Eigen::Vector2d corners[4] = {RoiToImage(h.roi, {0, 0}), RoiToImage(h.roi, {1, 0}),
                                        RoiToImage(h.roi, {1, 1}), RoiToImage(h.roi, {0, 1})};
    for (int k = 0; k < 4; ++k)
      cv::line(out, pt(corners[k]), pt(corners[(k + 1) % 4]), {255, 255, 255}, thick, cv::LINE_AA);
    for (int i = 1; i < kNumHandJoints; ++i) {
      const int parent = ParentJoint(i);
      cv::line(out, pt(h.points[parent]), pt(h.points[i]), finger[(i - 1) / 4], thick, cv::LINE_AA);
    }
    for (int i = 0; i < kNumHandJoints; ++i) {
      const double c = std::clamp(h.confidence[i], 0.0, 1.0);
      cv::circle(out, pt(h.points[i]), static_cast<int>(std::lround(4 * scale)),
                 cv::Scalar(0, 255 * c, 255 * (1 - c)), cv::FILLED, cv::LINE_AA);
    }
    char label[80];
    std::snprintf(label, sizeof label, "%s %.2f  presence %.2f%s",
                  EnumToString(h.handedness).c_str(), h.handedness_score, h.presence,
                  h.tracked ? "  tracked" : "");
    const Eigen::Vector2d top = RoiToImage(h.roi, {0, 0});
    cv::putText(out, label, pt(top) + cv::Point2d(0, -6 * scale), cv::FONT_HERSHEY_SIMPLEX,
                0.6 * scale, {255, 255, 255}, thick, cv::LINE_AA);
  }
  return out;
}

}  // namespace handrig
