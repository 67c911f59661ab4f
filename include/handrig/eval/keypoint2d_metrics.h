#pragma once
// 2D hand keypoint accuracy: the keypoints2d stage's detections (keypoints/2d.json: per image, the
// hand candidates, 21 points each in MediaPipe order, in the undistorted dense image's pixels)
// against the GT joints projected into the same dense cameras (aligned to the GT frame).
//
// A view counts when GT says the hand is fully visible in it: all 21 GT joints lie in front of
// the camera and inside the image. Its scale is the diagonal of the GT hand's bounding box in the
// image: of the GT hand mesh's vertices distal to the wrist (the plane through the wrist joint
// whose normal points to the middle finger's MCP), so the forearm stub is left out. The hand is
// detected in a view when 2d.json has a candidate there; of several candidates (a second hand in
// the photo) the one nearest the GT (smallest median point error) is scored.
#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "handrig/core/hand_joints.h"
#include "handrig/eval/depth_metrics.h"
#include "handrig/eval/joint_metrics.h"
#include "handrig/io/ply.h"

namespace handrig {

// One hand candidate of one image, as read from 2d.json.
struct DetectedHand2d {
  std::array<Eigen::Vector2d, kNumHandJoints> points;  // pixels
  std::optional<Handedness> side;
};

// {image name: candidates} from keypoints/2d.json ({"images": [{"name", "hands": [{"points",
// "handedness"}]}]}). Throws Error on another shape.
std::vector<std::pair<std::string, std::vector<DetectedHand2d>>> ParseDetectedHands2d(
    const nlohmann::json& json);

// One fully visible view: the scored candidate's point errors over the view's hand diagonal.
struct Keypoint2dView {
  std::string name;
  bool detected = false;
  double hand_diagonal_px = 0;
  std::array<double, kNumHandJoints> error_fraction{};  // when detected
  bool handedness_correct = false;                      // when detected and both sides known
};

// The GT view of an image: its 21 joints and its hand's box diagonal in `rec`'s pixels, or
// nullopt when the hand is not fully visible there. gt_joints and gt_hand are in the GT frame;
// rec_from_gt_world maps that frame into rec's camera (TransformCamFromWorld).
struct GtHandView {
  std::array<Eigen::Vector2d, kNumHandJoints> joints;
  double hand_diagonal_px = 0;
};
std::optional<GtHandView> ProjectGtHand(const std::array<Eigen::Vector3d, kNumHandJoints>& gt_joints,
                                        const TriangleMesh& gt_hand, const Camera& rec,
                                        const Rigid3d& rec_from_gt_world);

// Scores the candidates of one fully visible view (empty: not detected).
Keypoint2dView ScoreKeypoints2d(const std::string& name, const GtHandView& gt,
                                const std::vector<DetectedHand2d>& candidates,
                                std::optional<Handedness> gt_side);

// Keys: num_views (images with a GT pose and a 2d.json entry), num_fully_visible, num_detected
// (of those), detected_fraction, median_error_fraction and p90_error_fraction (over every point
// of the detected fully visible views, as a fraction of the view's hand diagonal),
// per_joint_median_error_fraction (21 numbers), handedness_correct_fraction (of the detected
// views), worst_view (the largest median error) and per_view {name: median error fraction, or
// null when not detected}; {"missing": reason} when no view is fully visible.
nlohmann::json Keypoints2dToJson(const std::vector<Keypoint2dView>& views, int num_views);

}  // namespace handrig
