// The keypoints stages: MediaPipe hand detection in every undistorted image (keypoints2d) and the
// 21 joints in 3D (keypoints3d).
#include <chrono>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/core/progress.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/image.h"
#include "handrig/keypoints/hand_detector.h"
#include "handrig/keypoints/joints3d.h"
#include "pipeline/stages.h"

namespace handrig {

namespace {

// The folder holding node_modules/@mediapipe/hands: $HANDRIG_MODELS_DIR, else the source tree's
// models/ where scripts/setup.sh puts them.
std::filesystem::path ModelsDir() {
  if (const char* dir = std::getenv("HANDRIG_MODELS_DIR"); dir && *dir) return dir;
  return HANDRIG_DEFAULT_MODELS_DIR;
}

// Registered images in model order.
std::vector<Image> ImagesInOrder(const SparseModel& model) {
  std::vector<Image> images;
  for (const auto& [id, image] : model.images) images.push_back(image);
  return images;
}

cv::Mat Downscaled(const cv::Mat& image, int max_side) {
  const double scale = static_cast<double>(max_side) / std::max(image.cols, image.rows);
  if (scale >= 1) return image;
  cv::Mat out;
  cv::resize(image, out, {}, scale, scale, cv::INTER_AREA);
  return out;
}

// A registered image as a view for triangulation, with its hands and no depth map.
JointView ViewOf(const SparseModel& model, const Image& image,
                 const std::vector<HandDetection>& hands) {
  JointView view{image.name,
                 model.cameras.at(image.camera_id),
                 {image.cam_from_world_rotation, image.cam_from_world_translation},
                 {},
                 {}};
  for (const HandDetection& hand : hands) view.hands.push_back(hand);
  return view;
}

}  // namespace

StageResult RunKeypoints2dStage(StageContext& ctx) {
  const HandDetectorOptions& options = ctx.config->keypoints2d;
  const SparseModel model = ReadSparseModel(ctx.In("dense/sparse"));
  const std::vector<Image> registered = ImagesInOrder(model);
  const auto overlays = ctx.Out("keypoints/overlays/.keep").parent_path();
  std::vector<ImageHands> images(registered.size());
  auto load = [&](int i) { return ReadImage(ctx.In("dense/images") / registered[i].name); };
  auto keep = [&](int i, const cv::Mat& bgr, const std::vector<HandDetection>& hands) {
    images[i] = {registered[i].name, bgr.cols, bgr.rows, hands};
    spdlog::debug("keypoints2d: {}: {} hand(s){}{}", registered[i].name, hands.size(),
                  hands.empty() ? "" : fmt::format(", presence {:.2f}", hands[0].presence),
                  !hands.empty() && hands[0].tracked ? " (tracked from the other photos)" : "");
    const auto overlay = std::filesystem::path(registered[i].name).replace_extension(".jpg");
    WriteJpeg(overlays / overlay, Downscaled(DrawOverlay(bgr, hands), 1024), 85);
  };
  Progress progress("keypoints2d", static_cast<long>(registered.size()));
  const auto start = std::chrono::steady_clock::now();
  DetectHandsParallel(ModelsDir(), options, static_cast<int>(registered.size()), load,
                      [&](int i, const cv::Mat& bgr, const std::vector<HandDetection>& hands) {
                        keep(i, bgr, hands);
                        progress.Tick();
                      });
  int with_hand = 0;
  for (const ImageHands& image : images) with_hand += !image.hands.empty();
  if (with_hand == 0)
    throw InputError("no hand was found in any of the " + std::to_string(images.size()) + " photos",
                     "the MediaPipe palm detector found no palm in any undistorted image "
                     "(WS/dense/images)",
                     "photograph the whole hand, open and filling a good part of the frame, in "
                     "even light against a contrasting background");

  int tracked = 0;
  if (options.track_missed_views) {
    std::vector<JointView> views;
    for (size_t i = 0; i < registered.size(); ++i)
      views.push_back(ViewOf(model, registered[i], images[i].hands));
    const std::vector<TrackStart> starts = TrackStartsFromOtherViews(views);
    TrackHandsParallel(ModelsDir(), options, starts, load,
                       [&](int i, const cv::Mat& bgr, const std::vector<HandDetection>& hands) {
                         if (hands.empty()) return;
                         keep(i, bgr, hands);
                         ++tracked;
                       });
    spdlog::debug("keypoints2d: {} of {} photos without a palm searched again, {} found",
                  starts.size(), images.size() - with_hand, tracked);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  int left = 0, right = 0;
  for (const ImageHands& image : images) {
    if (image.hands.empty()) continue;
    (image.hands[0].handedness == Handedness::kLeft ? left : right) += 1;
  }
  with_hand += tracked;
  WriteJson(ctx.Out("keypoints/2d.json"), ToJson(images));

  const double per_view = seconds / std::max<size_t>(1, images.size());
  StageResult result;
  result.summary = {{"images", images.size()}, {"images_with_hand", with_hand},
                    {"tracked", tracked},      {"left", left},
                    {"right", right},          {"seconds_per_view", per_view}};
  result.line = fmt::format(
      "a hand in {} of {} images ({} right, {} left; {} tracked from the other photos), {:.2f} s "
      "per view",
      with_hand, images.size(), right, left, tracked, per_view);
  return result;
}

StageResult RunKeypoints3dStage(StageContext& ctx) {
  const SparseModel model = ReadSparseModel(ctx.In("dense/sparse"));
  std::map<std::string, std::vector<HandDetection>> detected;
  for (ImageHands& image : ImageHandsFromJson(ReadJson(ctx.In("keypoints/2d.json"))))
    detected[image.name] = std::move(image.hands);

  std::vector<JointView> views;
  int without_depth = 0;
  for (const Image& image : ImagesInOrder(model)) {
    JointView view = ViewOf(model, image, detected[image.name]);
    if (!view.hands.empty()) {
      view.depth = ReadDepthMap(ctx, image.name);
      without_depth += view.depth.width == 0;
    }
    views.push_back(std::move(view));
  }
  if (without_depth > 0)
    spdlog::warn("keypoints3d: {} views with a hand have no depth map", without_depth);

  const Joints3dResult joints = EstimateJoints3d(views, ctx.config->keypoints3d);
  for (const std::string& w : joints.warnings) spdlog::warn("keypoints3d: {}", w);
  WriteJson(ctx.Out("keypoints/joints3d.json"), ToJson(joints));

  int triangulated = 0, from_depth = 0;
  double rms = 0;
  for (const Joint3d& j : joints.joints) {
    triangulated += j.source == JointSource::kTriangulated;
    from_depth += j.source == JointSource::kDepth;
    if (j.source == JointSource::kTriangulated) rms += j.reprojection_rms_px;
  }
  rms /= std::max(1, triangulated);
  StageResult result;
  result.summary = {{"handedness", EnumToString(joints.handedness)},
                    {"handedness_agreement", joints.handedness_agreement},
                    {"joints_triangulated", triangulated},
                    {"joints_from_depth", from_depth},
                    {"mean_reprojection_rms_px", rms},
                    {"views_used", joints.views_used.size()},
                    {"views_rejected", joints.views_rejected},
                    {"warnings", joints.warnings}};
  result.line = fmt::format(
      "{} hand: {} joints triangulated, {} from depth, {} views used, "
      "{:.1f} px rms",
      EnumToString(joints.handedness), triangulated, from_depth, joints.views_used.size(), rms);
  return result;
}

}  // namespace handrig
