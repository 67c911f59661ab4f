#include "handrig/eval/mask_metrics.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>

#include "handrig/core/error.h"
#include "handrig/eval/alignment.h"
#include "cast_region.h"

namespace handrig {

namespace fs = std::filesystem;

namespace {

cv::Mat ProximalHandPixels(const cv::Mat& gt_mask, const PosedCamera& gt, const GtWristCut& cut,
                           const RayCaster& caster) {
  cv::Mat proximal(gt_mask.size(), CV_8UC1, cv::Scalar(0));
  const TriangleMesh& mesh = *cut.gt_hand;
  eval_internal::CastRegion(
      caster, gt.camera, gt.cam_from_world, gt_mask > 127, [&](int x, int y, const RayHit& hit) {
        if (!hit.hit()) return;
        const Eigen::Vector3i& f = mesh.faces[hit.triangle];
        const Eigen::Vector2f& b = hit.barycentric;
        const Eigen::Vector3f point = (1 - b.x() - b.y()) * mesh.vertices[f[0]] +
                                      b.x() * mesh.vertices[f[1]] + b.y() * mesh.vertices[f[2]];
        if (cut.normal.dot(point.cast<double>()) < cut.offset) proximal.at<uint8_t>(y, x) = 255;
      });
  return proximal;
}

}  // namespace

MaskScore CompareMasks(const cv::Mat& rec_mask, const PosedCamera& rec, const cv::Mat& gt_mask,
                       const FloatMap& gt_depth, const PosedCamera& gt, const Sim3& gt_from_rec,
                       const cv::Mat& ignore) {
  HR_CHECK(rec_mask.type() == CV_8UC1 && rec_mask.cols == rec.camera.width &&
               rec_mask.rows == rec.camera.height,
           "the reconstructed mask must be CV_8UC1 of its camera's size");
  HR_CHECK(gt_mask.type() == CV_8UC1 && gt_mask.cols == gt.camera.width &&
               gt_mask.rows == gt.camera.height &&
               (gt_depth.width == 0 ||
                (gt_depth.width == gt.camera.width && gt_depth.height == gt.camera.height)),
           "the GT mask and depth map must have the GT camera's size");
  HR_CHECK(ignore.empty() || (ignore.type() == CV_8UC1 && ignore.size() == gt_mask.size()),
           "the ignore mask must be CV_8UC1 of the GT camera's size");
  const Rigid3d rec_from_gt_world = TransformCamFromWorld(gt_from_rec, rec.cam_from_world);
  const Rigid3d gt_world_from_cam = gt.cam_from_world.Inverse();
  MaskScore s;
  for (int row = 0; row < gt_mask.rows; ++row) {
    const uint8_t* gt_row = gt_mask.ptr<uint8_t>(row);
    for (int col = 0; col < gt_mask.cols; ++col) {
      if (!ignore.empty() && ignore.at<uint8_t>(row, col)) continue;
      const bool in_gt = gt_row[col] > 127;
      bool in_rec = false;
      const float z = gt_depth.width > 0 ? gt_depth.at(row, col) : 1.0f;
      if (z > 0) {
        const Eigen::Vector3d ray = CameraRayFromImage(gt.camera, {col + 0.5, row + 0.5});
        // Without depth the ray's direction only: the same photo, so the aligned camera centres
        // differ by the alignment error alone (~mm at a hand's distance: sub-pixel).
        const Eigen::Vector3d p =
            gt_depth.width > 0 ? rec_from_gt_world * (gt_world_from_cam * (z * ray))
                               : rec_from_gt_world.rotation * (gt_world_from_cam.rotation * ray);
        if (p.z() > 0) {
          const Eigen::Vector2d px = ImageFromCamera(rec.camera, p);
          const int c = static_cast<int>(std::floor(px.x())),
                    r = static_cast<int>(std::floor(px.y()));
          in_rec = c >= 0 && r >= 0 && c < rec_mask.cols && r < rec_mask.rows &&
                   rec_mask.at<uint8_t>(r, c) > 127;
        }
      }
      s.gt_pixels += in_gt;
      s.rec_pixels += in_rec;
      s.intersection += in_gt && in_rec;
      s.union_pixels += in_gt || in_rec;
    }
  }
  s.iou = s.union_pixels == 0 ? 1 : static_cast<double>(s.intersection) / s.union_pixels;
  return s;
}

cv::Mat ProximalHandPixels(const cv::Mat& gt_mask, const PosedCamera& gt, const GtWristCut& cut) {
  HR_CHECK(cut.gt_hand != nullptr, "the wrist cut needs the GT hand mesh");
  const RayCaster caster(cut.gt_hand->vertices, cut.gt_hand->faces);
  return ProximalHandPixels(gt_mask, gt, cut, caster);
}

nlohmann::json EvaluateMasks(const fs::path& workspace, const fs::path& gt_dir,
                             const SparseModel& gt_model, const Sim3& gt_from_rec,
                             const std::optional<GtWristCut>& cut) {
  const SparseModel dense = ReadSparseModel(workspace / "dense" / "sparse");
  std::optional<RayCaster> gt_caster;
  if (cut) gt_caster.emplace(cut->gt_hand->vertices, cut->gt_hand->faces);
  double proximal_fraction = 0;
  std::vector<MaskScore> scores;
  for (const ImagePair& pair : MatchImagesByStem(dense, gt_model)) {
    const Image& gt_image = gt_model.images.at(pair.gt_image_id);
    const Image& rec_image = dense.images.at(pair.rec_image_id);
    const std::string stem = ImageStem(gt_image.name);
    const fs::path rec_path =
        workspace / "segment" / "masks" / (ImageStem(rec_image.name) + ".png");
    const fs::path gt_path = gt_dir / "masks" / (stem + ".png");
    const fs::path depth_path = gt_dir / "depth" / (stem + ".bin");
    if (!fs::exists(rec_path) || !fs::exists(gt_path)) continue;
    const cv::Mat rec_mask = cv::imread(rec_path.string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat gt_mask = cv::imread(gt_path.string(), cv::IMREAD_GRAYSCALE);
    if (rec_mask.empty()) throw Error("cannot read the hand mask " + rec_path.string());
    if (gt_mask.empty()) throw Error("cannot read the GT mask " + gt_path.string());
    const PosedCamera rec{
        dense.cameras.at(rec_image.camera_id),
        {rec_image.cam_from_world_rotation, rec_image.cam_from_world_translation}};
    const PosedCamera gt{gt_model.cameras.at(gt_image.camera_id),
                         {gt_image.cam_from_world_rotation, gt_image.cam_from_world_translation}};
    const cv::Mat ignore = cut ? ProximalHandPixels(gt_mask, gt, *cut, *gt_caster) : cv::Mat();
    MaskScore s = CompareMasks(rec_mask, rec, gt_mask,
                               fs::exists(depth_path) ? ReadColmapMap(depth_path) : FloatMap{}, gt,
                               gt_from_rec, ignore);
    if (s.union_pixels == 0) continue;
    const int gt_hand_pixels = cv::countNonZero(gt_mask > 127);
    if (cut && gt_hand_pixels > 0)
      proximal_fraction += static_cast<double>(cv::countNonZero(ignore)) / gt_hand_pixels;
    s.name = rec_image.name;
    scores.push_back(s);
  }
  if (scores.empty()) return {{"missing", "no view has both a segment/masks mask and a GT mask"}};
  std::vector<double> ious;
  nlohmann::json per_view = nlohmann::json::object();
  for (const MaskScore& s : scores) {
    ious.push_back(s.iou);
    per_view[s.name] = s.iou;
  }
  const auto worst = std::min_element(scores.begin(), scores.end(),
                                      [](const auto& a, const auto& b) { return a.iou < b.iou; });
  std::vector<double> sorted = ious;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  const double median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  double mean = 0, precision = 0, recall = 0;
  for (double x : ious) mean += x / n;
  for (const MaskScore& s : scores) {
    precision += (s.rec_pixels ? static_cast<double>(s.intersection) / s.rec_pixels : 0) / n;
    recall += (s.gt_pixels ? static_cast<double>(s.intersection) / s.gt_pixels : 0) / n;
  }
  return {{"num_views", n},
          {"iou_median", median},
          {"iou_mean", mean},
          {"iou_min", sorted.front()},
          {"precision_mean", precision},
          {"recall_mean", recall},
          {"worst_view", worst->name},
          {"wrist_cut", cut ? "applied: GT hand pixels proximal to the cut left out"
                            : "not applied (segment/segment.json has no wrist_cut)"},
          {"proximal_fraction_mean", proximal_fraction / n},
          {"per_view", per_view}};
}

}  // namespace handrig
