// The surface stages: the hand's points and masks out of the fused cloud (segment), and the closed
// hand mesh (mesh).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/core/progress.h"
#include "handrig/core/threads.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/hand_joints3d.h"
#include "handrig/io/image.h"
#include "handrig/io/ply.h"
#include "handrig/keypoints/hand_detector.h"
#include "handrig/mesh/mesh.h"
#include "handrig/segment/segment.h"
#include "pipeline/stages.h"

namespace handrig {

namespace {

// The registered images in the order of the images file: the index space of fused.ply.vis.
std::vector<const Image*> ImagesInFileOrder(const SparseModel& model) {
  std::vector<const Image*> images;
  for (uint32_t id : model.image_order) images.push_back(&model.images.at(id));
  return images;
}

nlohmann::json PlaneJson(const Plane3& plane) {
  return {{"normal", {plane.normal.x(), plane.normal.y(), plane.normal.z()}},
          {"offset", plane.offset}};
}

CutPlane CutPlaneFromJson(const nlohmann::json& json) {
  const auto& n = json.at("normal");
  return {{n[0].get<double>(), n[1].get<double>(), n[2].get<double>()},
          json.at("offset").get<double>()};
}

// A depth map resized to its camera's size (nearest: depth must not blend across edges).
FloatMap DepthAtCameraSize(FloatMap depth, const Camera& camera) {
  if (depth.width == 0 || (depth.width == camera.width && depth.height == camera.height))
    return depth;
  const cv::Mat small(depth.height, depth.width, CV_32FC1, depth.data.data());
  cv::Mat large;
  cv::resize(small, large, {camera.width, camera.height}, 0, 0, cv::INTER_NEAREST);
  FloatMap out = FloatMap::Filled(camera.width, camera.height, 1);
  std::memcpy(out.data.data(), large.ptr<float>(), out.data.size() * sizeof(float));
  return out;
}

std::map<std::string, std::vector<Eigen::Vector2d>> Keypoints2dByImage(const StageContext& ctx) {
  std::map<std::string, std::vector<Eigen::Vector2d>> out;
  for (const ImageHands& image : ImageHandsFromJson(ReadJson(ctx.In("keypoints/2d.json"))))
    if (!image.hands.empty())
      out[image.name].assign(image.hands[0].points.begin(), image.hands[0].points.end());
  return out;
}

}  // namespace

StageResult RunSegmentStage(StageContext& ctx) {
  const SegmentOptions& options = ctx.config->segment;
  const SparseModel model = ReadSparseModel(ctx.In("dense/sparse"));
  std::vector<SegmentView> views;
  for (const Image* image : ImagesInFileOrder(model))
    views.push_back({image->name,
                     model.cameras.at(image->camera_id),
                     {image->cam_from_world_rotation, image->cam_from_world_translation}});
  const HandJoints3d joints = HandJoints3dFromJson(ReadJson(ctx.In("keypoints/joints3d.json")));
  const PointCloud cloud = ReadPlyPointCloud(ctx.In("dense/fused.ply"));
  const auto visibility = ReadPointVisibility(ctx.In("dense/fused.ply.vis"));

  SegmentResult r =
      SegmentHandPoints({cloud, visibility, views, joints, joints.metres_per_unit}, options);
  WritePlyPointCloud(ctx.Out("segment/hand_points.ply"), r.hand_points);
  WritePointVisibility(ctx.Out("segment/hand_points.ply.vis"), r.hand_visibility);

  const HandMasker masker(r, options, joints.metres_per_unit);
  const auto keypoints = Keypoints2dByImage(ctx);
  const auto masks_dir = ctx.Out("segment/masks/.keep").parent_path();
  std::vector<MaskStats> stats(views.size());
  Progress progress("masks", static_cast<long>(views.size()));
  ParallelFor(0, static_cast<int>(views.size()), [&](int v) {
    const SegmentView& view = views[v];
    const cv::Mat image = ReadImage(ctx.In("dense/images") / view.name);
    const FloatMap depth = DepthAtCameraSize(ReadDepthMap(ctx, view.name), view.camera);
    const auto it = keypoints.find(view.name);
    const HandMask mask = masker.Mask(
        view, image, depth, it == keypoints.end() ? std::vector<Eigen::Vector2d>{} : it->second);
    const auto png = masks_dir / std::filesystem::path(view.name).replace_extension(".png");
    if (!cv::imwrite(png.string(), mask.mask))
      throw Error("cannot write " + png.string(), "OpenCV could not encode or write the mask");
    stats[v] = mask.stats;
    progress.Tick();
  });
  r.summary.masks = stats;

  nlohmann::json planes = nlohmann::json::array();
  for (const Plane3& p : r.planes) planes.push_back(PlaneJson(p));
  WriteJson(ctx.Out("segment/segment.json"),
            {{"metres_per_unit", joints.metres_per_unit},
             {"planes", planes},
             {"wrist_cut", r.wrist_cut ? PlaneJson(*r.wrist_cut) : nlohmann::json(nullptr)},
             {"summary", ToJson(r.summary)}});

  std::vector<int> areas;
  for (const MaskStats& s : stats) areas.push_back(s.area_px);
  std::nth_element(areas.begin(), areas.begin() + areas.size() / 2, areas.end());
  StageResult result;
  result.summary = {{"input_points", r.summary.input_points},
                    {"hand_points", r.summary.hand_points},
                    {"planes", r.summary.num_planes},
                    {"used_joints", r.summary.used_joints},
                    {"median_mask_area_px", areas.empty() ? 0 : areas[areas.size() / 2]},
                    {"warnings", r.summary.warnings}};
  result.line =
      fmt::format("{} hand points of {}, {} plane(s) removed, {} masks", r.summary.hand_points,
                  r.summary.input_points, r.summary.num_planes, stats.size());
  return result;
}

namespace {

// The hand mask of a view (segment/masks), or an empty Mat when there is none.
cv::Mat ReadHandMask(const StageContext& ctx, const std::string& image_name) {
  const auto png =
      ctx.In("segment/masks") / std::filesystem::path(image_name).replace_extension(".png");
  if (!std::filesystem::exists(png)) return {};
  cv::Mat mask = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
  if (mask.empty())
    throw Error("cannot read the hand mask " + png.string(), "OpenCV could not decode it",
                "re-run the segment stage");
  return mask;
}

// The geometric (consistency-filtered) depth map of a view, min-pooled by `downsample` for
// free-space carving; empty when there is none (the noisier photometric maps are not used: one
// wrong far depth carves hand away).
FloatMap ReadCarvingDepth(const StageContext& ctx, const std::string& image_name,
                          int downsample) {
  const auto path = ctx.In("dense/stereo/depth_maps") / (image_name + ".geometric.bin");
  if (!std::filesystem::exists(path)) return {};
  return MinPoolDepth(ReadColmapMap(path), downsample);
}

}  // namespace

StageResult RunMeshStage(StageContext& ctx) {
  const MeshOptions& options = ctx.config->mesh;
  const SparseModel model = ReadSparseModel(ctx.In("dense/sparse"));
  const std::vector<const Image*> images = ImagesInFileOrder(model);
  std::vector<Eigen::Vector3d> centres;
  for (const Image* image : images) centres.push_back(image->CameraCenter());
  // Per view the segment stage's hand mask and the MVS depth map, for carving (a view without
  // them does not carve). The depth maps are in the points' frame (dense/sparse).
  std::vector<MeshView> views(images.size());
  ParallelFor(0, static_cast<int>(images.size()), [&](int i) {
    const Image& image = *images[i];
    MeshView& v = views[i];
    v.camera = model.cameras.at(image.camera_id);
    v.cam_from_world = {image.cam_from_world_rotation, image.cam_from_world_translation};
    if (options.carve_min_views > 0) v.mask = ReadHandMask(ctx, image.name);
    if (options.freespace_min_views > 0)
      v.depth = ReadCarvingDepth(ctx, image.name, options.freespace_depth_downsample);
  });
  std::erase_if(views, [](const MeshView& v) { return v.mask.empty() && v.depth.width == 0; });
  const nlohmann::json segment = ReadJson(ctx.In("segment/segment.json"));
  const PointCloud points = ReadPlyPointCloud(ctx.In("segment/hand_points.ply"));
  const auto visibility = ReadPointVisibility(ctx.In("segment/hand_points.ply.vis"));

  std::optional<CutPlane> wrist_cut;
  if (!segment.at("wrist_cut").is_null()) wrist_cut = CutPlaneFromJson(segment.at("wrist_cut"));
  MeshInput input{points, visibility, centres, wrist_cut};
  input.metres_per_unit = segment.at("metres_per_unit").get<double>();
  for (const auto& plane : segment.at("planes"))
    input.support_planes.push_back(CutPlaneFromJson(plane));
  input.views = std::move(views);
  if (options.tube_prior) {
    // The finger bones' directions and extents for the tube prior (same world frame and units).
    const HandJoints3d joints = HandJoints3dFromJson(ReadJson(ctx.In("keypoints/joints3d.json")));
    input.joints.resize(kNumHandJoints);
    for (int j = 0; j < kNumHandJoints; ++j)
      if (joints.confidence[j] > 0) input.joints[j] = joints.position[j];
  }

  MeshSummary summary;
  const TriangleMesh mesh = ReconstructHandMesh(input, options, &summary);
  WritePlyMesh(ctx.Out("mesh/hand.ply"), mesh);

  StageResult result;
  result.summary = ToJson(summary);
  result.line = fmt::format("{} faces, {} component(s), {}, genus {}, {:.0f} ml",
                            summary.final.faces, summary.final.components,
                            summary.final.watertight ? "watertight" : "NOT watertight",
                            summary.final.genus, summary.volume_ml);
  if (options.tube_prior)
    result.line +=
        fmt::format(", {}/{} finger tubes", summary.tube_bones_used, summary.tube_bones.size());
  return result;
}

}  // namespace handrig
