#include "handrig/eval/keypoint2d_metrics.h"

#include <algorithm>
#include <limits>

#include "handrig/core/error.h"
#include "handrig/eval/stats.h"

namespace handrig {

namespace {

double Median(std::vector<double> values) { return Percentile(std::move(values), 0.5); }

bool InsideImage(const Camera& camera, const Eigen::Vector2d& px) {
  return px.x() >= 0 && px.y() >= 0 && px.x() <= camera.width && px.y() <= camera.height;
}

}  // namespace

std::vector<std::pair<std::string, std::vector<DetectedHand2d>>> ParseDetectedHands2d(
    const nlohmann::json& json) {
  std::vector<std::pair<std::string, std::vector<DetectedHand2d>>> images;
  try {
    for (const nlohmann::json& image : json.at("images")) {
      std::vector<DetectedHand2d> hands;
      for (const nlohmann::json& hand : image.at("hands")) {
        const nlohmann::json& points = hand.at("points");
        if (!points.is_array() || points.size() != kNumHandJoints)
          throw Error("a hand in keypoints/2d.json does not have 21 points");
        DetectedHand2d detected;
        for (int j = 0; j < kNumHandJoints; ++j)
          detected.points[j] = {points[j].at(0).get<double>(), points[j].at(1).get<double>()};
        Handedness side;
        if (hand.contains("handedness") &&
            EnumFromString(hand["handedness"].get<std::string>(), &side))
          detected.side = side;
        hands.push_back(detected);
      }
      images.emplace_back(image.at("name").get<std::string>(), std::move(hands));
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error("keypoints/2d.json is malformed", e.what());
  }
  return images;
}

std::optional<GtHandView> ProjectGtHand(const std::array<Eigen::Vector3d, kNumHandJoints>& gt_joints,
                                        const TriangleMesh& gt_hand, const Camera& rec,
                                        const Rigid3d& rec_from_gt_world) {
  GtHandView view;
  for (int j = 0; j < kNumHandJoints; ++j) {
    const Eigen::Vector3d p = rec_from_gt_world * gt_joints[j];
    if (p.z() <= 0) return std::nullopt;
    view.joints[j] = ImageFromCamera(rec, p);
    if (!InsideImage(rec, view.joints[j])) return std::nullopt;
  }
  const Eigen::Vector3d wrist = gt_joints[kWristJoint];
  const Eigen::Vector3d distal = (gt_joints[DigitJoint(2, 0)] - wrist).normalized();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector2d hi = -lo;
  for (const Eigen::Vector3f& v : gt_hand.vertices) {
    if (distal.dot(v.cast<double>() - wrist) < 0) continue;
    const Eigen::Vector3d p = rec_from_gt_world * v.cast<double>();
    if (p.z() <= 0) continue;
    const Eigen::Vector2d px = ImageFromCamera(rec, p);
    lo = lo.cwiseMin(px);
    hi = hi.cwiseMax(px);
  }
  for (const Eigen::Vector2d& px : view.joints) {  // a GT mesh that misses the joints
    lo = lo.cwiseMin(px);
    hi = hi.cwiseMax(px);
  }
  view.hand_diagonal_px = (hi - lo).norm();
  if (!(view.hand_diagonal_px > 0)) return std::nullopt;
  return view;
}

Keypoint2dView ScoreKeypoints2d(const std::string& name, const GtHandView& gt,
                                const std::vector<DetectedHand2d>& candidates,
                                std::optional<Handedness> gt_side) {
  Keypoint2dView view;
  view.name = name;
  view.hand_diagonal_px = gt.hand_diagonal_px;
  double best = std::numeric_limits<double>::max();
  for (const DetectedHand2d& hand : candidates) {
    std::array<double, kNumHandJoints> errors;
    for (int j = 0; j < kNumHandJoints; ++j)
      errors[j] = (hand.points[j] - gt.joints[j]).norm() / gt.hand_diagonal_px;
    const double median = Median({errors.begin(), errors.end()});
    if (median >= best) continue;
    best = median;
    view.detected = true;
    view.error_fraction = errors;
    view.handedness_correct = hand.side && gt_side && *hand.side == *gt_side;
  }
  return view;
}

nlohmann::json Keypoints2dToJson(const std::vector<Keypoint2dView>& views, int num_views) {
  if (views.empty()) return {{"missing", "no view shows the whole GT hand"}};
  std::vector<double> all;
  std::array<std::vector<double>, kNumHandJoints> per_joint;
  int detected = 0, handedness_correct = 0;
  nlohmann::json per_view = nlohmann::json::object();
  std::string worst_view;
  double worst = -1;
  for (const Keypoint2dView& view : views) {
    if (!view.detected) {
      per_view[view.name] = nullptr;
      continue;
    }
    ++detected;
    handedness_correct += view.handedness_correct;
    for (int j = 0; j < kNumHandJoints; ++j) {
      all.push_back(view.error_fraction[j]);
      per_joint[j].push_back(view.error_fraction[j]);
    }
    const double median = Median({view.error_fraction.begin(), view.error_fraction.end()});
    per_view[view.name] = median;
    if (median > worst) {
      worst = median;
      worst_view = view.name;
    }
  }
  nlohmann::json json;
  json["num_views"] = num_views;
  json["num_fully_visible"] = views.size();
  json["num_detected"] = detected;
  json["detected_fraction"] = static_cast<double>(detected) / views.size();
  json["median_error_fraction"] = Median(all);
  json["p90_error_fraction"] = Percentile(all, 0.9);
  json["per_joint_median_error_fraction"] = nlohmann::json::array();
  for (const auto& errors : per_joint) json["per_joint_median_error_fraction"].push_back(Median(errors));
  json["handedness_correct_fraction"] =
      detected == 0 ? 0.0 : static_cast<double>(handedness_correct) / detected;
  json["worst_view"] = worst_view;
  json["per_view"] = per_view;
  return json;
}

}  // namespace handrig
