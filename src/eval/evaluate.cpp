#include "handrig/eval/evaluate.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <functional>
#include <initializer_list>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <string_view>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/eval/alignment.h"
#include "handrig/eval/depth_metrics.h"
#include "handrig/eval/finger_separation.h"
#include "handrig/eval/joint_metrics.h"
#include "handrig/eval/keypoint2d_metrics.h"
#include "handrig/eval/mask_metrics.h"
#include "handrig/eval/sfm_metrics.h"
#include "handrig/eval/surface_metrics.h"
#include "handrig/eval/texture_metrics.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/image.h"
#include "handrig/io/ply.h"

namespace handrig {

namespace fs = std::filesystem;

namespace {

using Json = nlohmann::json;

struct GroundTruth {
  fs::path dir;
  SparseModel model;
  TriangleMesh hand_mesh;
  std::optional<HandJoints> joints;
  std::optional<Handedness> side;
};

Json Missing(const std::string& reason) { return {{"missing", reason}}; }

void RequireFile(const fs::path& path, const std::string& what) {
  if (!fs::exists(path)) {
    throw InputError("the ground truth has no " + what, path.string() + " does not exist",
                     "pass --gt OUT/gt for a capture made by `handrig synth OUT`");
  }
}

GroundTruth LoadGroundTruth(const fs::path& dir) {
  RequireFile(dir / "images.txt", "camera poses");
  RequireFile(dir / "hand_mesh.ply", "hand mesh");
  GroundTruth gt;
  gt.dir = dir;
  gt.model = ReadSparseModel(dir);
  gt.hand_mesh = ReadPlyMesh(dir / "hand_mesh.ply");
  if (fs::exists(dir / "joints.json")) {
    const Json joints = ReadJson(dir / "joints.json");
    gt.joints = ParseHandJoints(joints);
    gt.side = ParseHandedness(joints);
  }
  return gt;
}

Json LoadStages(const fs::path& workspace) {
  const fs::path path = workspace / "manifest.json";
  if (!fs::exists(path)) {
    throw InputError("not a workspace: " + workspace.string(), path.string() + " does not exist",
                     "pass the -w directory of a `handrig run-pipeline` run");
  }
  const Json manifest = ReadJson(path);
  return manifest.contains("stages") && manifest["stages"].is_object() ? manifest["stages"]
                                                                       : Json::object();
}

// "" when every named stage is done, else "<first missing> stage not done".
std::string NotDone(const Json& stages, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    if (!stages.contains(name) || stages[name].value("status", "") != "done") {
      return std::string(name) + " stage not done";
    }
  }
  return "";
}

Rigid3d PoseOf(const Image& image) {
  return {image.cam_from_world_rotation, image.cam_from_world_translation};
}

std::vector<Eigen::Vector3f> Transformed(const Sim3& sim3, const std::vector<Eigen::Vector3f>& in) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(in.size());
  for (const auto& p : in) out.push_back(sim3.Apply(p.cast<double>()).cast<float>());
  return out;
}

Json AlignmentToJson(const Alignment& a) {
  const Eigen::Matrix3d& r = a.gt_from_rec.rotation;
  Json rotation = Json::array();
  for (int i = 0; i < 3; ++i) rotation.push_back({r(i, 0), r(i, 1), r(i, 2)});
  const Eigen::Vector3d& t = a.gt_from_rec.translation;
  return {{"num_matched_images", a.pairs.size()},
          {"num_inliers", a.num_inliers},
          {"inlier_threshold_mm", a.inlier_threshold_m * 1e3},
          {"rms_inlier_error_mm", a.rms_inlier_error_m * 1e3},
          {"scale", a.gt_from_rec.scale},
          {"rotation", rotation},
          {"translation_m", {t.x(), t.y(), t.z()}}};
}

// The reconstructed depth map of an image: geometric if present, else photometric, else empty.
FloatMap ReadRecDepth(const fs::path& workspace, const std::string& name, Json* sources) {
  const fs::path dir = workspace / "dense" / "stereo" / "depth_maps";
  for (const char* kind : {"geometric", "photometric"}) {
    const fs::path path = dir / (name + "." + kind + ".bin");
    if (fs::exists(path)) {
      (*sources)[kind] = (*sources)[kind].get<int>() + 1;
      return ReadColmapMap(path);
    }
  }
  (*sources)["absent"] = (*sources)["absent"].get<int>() + 1;
  return {};
}

// The GT hand mask masks/<stem>.png (255 = hand), resized (nearest) to `size` unless size is
// empty; throws Error naming the file when it cannot be read.
cv::Mat ReadGtMask(const fs::path& path, const cv::Size& size = {}) {
  cv::Mat mask = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (mask.empty()) throw Error("cannot read the GT mask " + path.string());
  if (!size.empty() && mask.size() != size) cv::resize(mask, mask, size, 0, 0, cv::INTER_NEAREST);
  return mask;
}

Json EvaluateDepth(const fs::path& workspace, const GroundTruth& gt, const Sim3& gt_from_rec) {
  const SparseModel dense = ReadSparseModel(workspace / "dense" / "sparse");
  Json sources = {{"geometric", 0}, {"photometric", 0}, {"absent", 0}};
  DepthErrors errors;
  for (const ImagePair& pair : MatchImagesByStem(dense, gt.model)) {
    const Image& gt_image = gt.model.images.at(pair.gt_image_id);
    const std::string stem = ImageStem(gt_image.name);
    const fs::path gt_depth_path = gt.dir / "depth" / (stem + ".bin");
    const fs::path mask_path = gt.dir / "masks" / (stem + ".png");
    if (!fs::exists(gt_depth_path) || !fs::exists(mask_path)) continue;
    const cv::Mat mask = ReadGtMask(mask_path);
    const Image& rec_image = dense.images.at(pair.rec_image_id);
    const FloatMap rec_depth = ReadRecDepth(workspace, rec_image.name, &sources);
    AccumulateDepthErrors(rec_depth, {dense.cameras.at(rec_image.camera_id), PoseOf(rec_image)},
                          ReadColmapMap(gt_depth_path), mask,
                          {gt.model.cameras.at(gt_image.camera_id), PoseOf(gt_image)}, gt_from_rec,
                          &errors);
  }
  if (errors.num_images == 0) return Missing("no GT depth maps and masks for the dense images");
  Json json = ToJson(SummariseDepthErrors(errors));
  json["depth_maps"] = sources;
  return json;
}

// A GT camera for a photo of another size (ingest may downscale): focal and principal point
// scaled; distortion coefficients are unitless and stay.
Camera ScaledToImage(Camera camera, const cv::Size& size) {
  if (camera.width == size.width && camera.height == size.height) return camera;
  const double sx = double(size.width) / camera.width, sy = double(size.height) / camera.height;
  const int num_focal =
      camera.model == CameraModel::kPinhole || camera.model == CameraModel::kOpenCV ? 2 : 1;
  if (num_focal == 2) {
    camera.params[0] *= sx;
    camera.params[1] *= sy;
  } else {
    camera.params[0] *= 0.5 * (sx + sy);
  }
  camera.params[num_focal] *= sx;
  camera.params[num_focal + 1] *= sy;
  camera.width = size.width;
  camera.height = size.height;
  return camera;
}

struct GtSceneViewFiles {
  const Image* image;
  fs::path depth, mask;
};

// The GT views that have a depth map and a mask.
std::vector<GtSceneViewFiles> SceneViewFiles(const GroundTruth& gt) {
  std::vector<GtSceneViewFiles> files;
  for (const auto& [id, image] : gt.model.images) {
    const std::string stem = ImageStem(image.name);
    GtSceneViewFiles f{&image, gt.dir / "depth" / (stem + ".bin"),
                       gt.dir / "masks" / (stem + ".png")};
    if (fs::exists(f.depth) && fs::exists(f.mask)) files.push_back(std::move(f));
  }
  return files;
}

// Calls fn for each GT view that has a depth map and a mask, one loaded at a time.
void ForEachGtSceneView(const GroundTruth& gt, const std::function<void(const GtSceneView&)>& fn) {
  for (const GtSceneViewFiles& f : SceneViewFiles(gt)) {
    GtSceneView view;
    view.depth = ReadColmapMap(f.depth);
    const cv::Size size(view.depth.width, view.depth.height);
    view.camera = ScaledToImage(gt.model.cameras.at(f.image->camera_id), size);
    view.cam_from_world = PoseOf(*f.image);
    view.mask = ReadGtMask(f.mask, size);
    fn(view);
  }
}

constexpr double kOnSurface = 1.5e-3;  // a point this close to a view's GT depth lies on it

// The fused cloud's points near the GT hand, less those the GT views show to be the scene beside
// it (the table along the fingers' edges lies within millimetres of the hand's surface).
Json EvaluateFused(const fs::path& workspace, const GroundTruth& gt, const Sim3& gt_from_rec) {
  const PointCloud cloud = ReadPlyPointCloud(workspace / "dense" / "fused.ply");
  std::vector<Eigen::Vector3d> points;
  points.reserve(cloud.size());
  for (const auto& p : cloud.positions) points.push_back(gt_from_rec.Apply(p.cast<double>()));
  SurfaceVotes votes;
  const int views = static_cast<int>(SceneViewFiles(gt).size());
  ForEachGtSceneView(
      gt, [&](const GtSceneView& view) { AddSurfaceVotes(points, view, kOnSurface, &votes); });
  size_t background = 0;
  if (views > 0) {
    const std::vector<bool> is_background = SeenAsBackground(votes);
    size_t kept = 0;
    for (size_t i = 0; i < points.size(); ++i)
      if (!is_background[i]) points[kept++] = points[i];
    background = points.size() - kept;
    points.resize(kept);
  }
  const MeshDistance gt_surface(gt.hand_mesh.vertices, gt.hand_mesh.faces);
  Json json = ToJson(CompareCloudToMesh(points, gt_surface));
  json["num_points"] = cloud.size();
  json["num_seen_as_background"] = background;
  json["background_views"] = views;
  return json;
}

// The segment stage's wrist cut {normal . x >= offset keeps the hand}, moved into the GT frame.
std::optional<std::pair<Eigen::Vector3d, double>> WristCutInGtFrame(const fs::path& workspace,
                                                                    const Sim3& gt_from_rec) {
  const fs::path file = workspace / "segment" / "segment.json";
  if (!fs::exists(file)) return std::nullopt;
  const Json segment = ReadJson(file);
  if (!segment.contains("wrist_cut") || !segment["wrist_cut"].is_object()) return std::nullopt;
  const auto& n = segment["wrist_cut"]["normal"];
  const Eigen::Vector3d normal(n[0].get<double>(), n[1].get<double>(), n[2].get<double>());
  const double offset = segment["wrist_cut"]["offset"].get<double>();
  // x_gt = s R x + t:  n . x - o = ((R n) . (x_gt - t)) / s - o.
  const double length = normal.norm();
  if (!(length > 0)) return std::nullopt;
  const Eigen::Vector3d gt_normal = gt_from_rec.rotation * normal / length;
  return std::make_pair(
      gt_normal, gt_normal.dot(gt_from_rec.translation) + gt_from_rec.scale * offset / length);
}

// Against the whole GT hand (the wrist cut does not reach the fingers).
Json FingerSeparationJson(const TriangleMesh& mesh_in_gt_frame, const GroundTruth& gt) {
  if (!gt.joints) return Missing("the ground truth has no joints.json");
  std::array<Eigen::Vector3d, kNumHandJoints> joints;
  for (int j = 0; j < kNumHandJoints; ++j) {
    if (!(*gt.joints)[j]) return Missing("the ground truth lacks a joint");
    joints[j] = *(*gt.joints)[j];
  }
  return ToJson(CompareFingerSeparation(mesh_in_gt_frame, gt.hand_mesh, joints));
}

// The mesh against the GT hand, with "by_sight" (CompareMeshesBySight) when the GT has views with
// depth maps and masks.
Json CompareWithGtHand(const TriangleMesh& mesh_in_gt_frame, const TriangleMesh& gt_hand,
                       const GroundTruth& gt) {
  const size_t views = SceneViewFiles(gt).size();
  if (views == 0) {
    Json json = ToJson(CompareMeshes(mesh_in_gt_frame, gt_hand));
    json["by_sight"] = Missing("the ground truth has no views with depth maps and masks");
    return json;
  }
  const SightOfPoints sight = [&](const std::vector<Eigen::Vector3d>& points) {
    SurfaceVotes votes;
    ForEachGtSceneView(
        gt, [&](const GtSceneView& view) { AddSurfaceVotes(points, view, kOnSurface, &votes); });
    return SightOf(votes);
  };
  const SightSplitComparison split = CompareMeshesBySight(mesh_in_gt_frame, gt_hand, sight);
  Json json = ToJson(split.all);
  json["by_sight"] = ToJson(split);
  json["by_sight"]["views"] = views;
  json["by_sight"]["on_surface_mm"] = kOnSurface * 1e3;
  return json;
}

Json EvaluateMesh(const fs::path& workspace, const fs::path& mesh_file, const GroundTruth& gt,
                  const Sim3& gt_from_rec) {
  TriangleMesh mesh = ReadPlyMesh(mesh_file);
  Json topology = ToJson(AnalyseTopology(mesh));
  if (mesh.faces.empty())
    return {{"missing", mesh_file.string() + " has no faces"}, {"topology", topology}};
  mesh.vertices = Transformed(gt_from_rec, mesh.vertices);
  TriangleMesh gt_hand = gt.hand_mesh;
  std::string wrist_cut = "not applied (segment/segment.json has no wrist_cut)";
  if (const auto cut = WristCutInGtFrame(workspace, gt_from_rec)) {
    constexpr double kMargin = 0.5e-3;  // the cap's faces lie on the plane
    mesh = FacesAbovePlane(mesh, cut->first, cut->second, kMargin);
    gt_hand = FacesAbovePlane(gt_hand, cut->first, cut->second, kMargin);
    wrist_cut =
        "applied to both meshes (0.5 mm margin: the cap and the GT's forearm stub left out)";
    if (mesh.faces.empty() || gt_hand.faces.empty())
      return {{"missing", "no surface is left beyond the wrist cut"}, {"topology", topology}};
  }
  Json json = CompareWithGtHand(mesh, gt_hand, gt);
  json["topology"] = topology;
  json["finger_separation"] = FingerSeparationJson(mesh, gt);
  json["wrist_cut"] = wrist_cut;
  json["file"] = mesh_file.string();
  return json;
}

Json EvaluateMasksBeyondCut(const fs::path& workspace, const GroundTruth& gt,
                            const Sim3& gt_from_rec) {
  std::optional<GtWristCut> cut;
  if (const auto plane = WristCutInGtFrame(workspace, gt_from_rec))
    cut = GtWristCut{&gt.hand_mesh, plane->first, plane->second};
  return EvaluateMasks(workspace, gt.dir, gt.model, gt_from_rec, cut);
}

Json EvaluateJoints(const fs::path& file, const GroundTruth& gt, const Sim3& gt_from_rec) {
  if (!gt.joints) return Missing("the ground truth has no joints.json");
  HandJoints joints;
  std::optional<Handedness> side;
  try {
    const Json json = ReadJson(file);
    joints = ParseHandJoints(json);
    side = ParseHandedness(json);
  } catch (const Error& e) {
    return Missing(file.filename().string() + " has no joints list: " + e.what());
  }
  for (auto& joint : joints) {
    if (joint) joint = gt_from_rec.Apply(*joint);
  }
  Json json = ToJson(CompareJoints(joints, *gt.joints));
  if (side) json["handedness"] = EnumToString(*side);
  if (side && gt.side) json["handedness_correct"] = *side == *gt.side;
  json["source"] = file.lexically_relative(file.parent_path().parent_path()).generic_string();
  return json;
}

// keypoints/2d.json against the GT joints projected into the aligned dense cameras.
Json EvaluateKeypoints2d(const fs::path& workspace, const GroundTruth& gt,
                         const Sim3& gt_from_rec) {
  if (!gt.joints) return Missing("the ground truth has no joints.json");
  std::array<Eigen::Vector3d, kNumHandJoints> gt_joints;
  for (int j = 0; j < kNumHandJoints; ++j) {
    if (!(*gt.joints)[j]) return Missing("the ground truth lacks a joint");
    gt_joints[j] = *(*gt.joints)[j];
  }
  const SparseModel dense = ReadSparseModel(workspace / "dense" / "sparse");
  std::map<std::string, std::vector<DetectedHand2d>> detections;
  for (auto& [name, hands] : ParseDetectedHands2d(ReadJson(workspace / "keypoints" / "2d.json")))
    detections[ImageStem(name)] = std::move(hands);
  std::vector<Keypoint2dView> views;
  int num_views = 0;
  for (const ImagePair& pair : MatchImagesByStem(dense, gt.model)) {
    const Image& image = dense.images.at(pair.rec_image_id);
    const auto found = detections.find(ImageStem(image.name));
    if (found == detections.end()) continue;
    ++num_views;
    const Rigid3d rec_from_gt_world = TransformCamFromWorld(
        gt_from_rec, {image.cam_from_world_rotation, image.cam_from_world_translation});
    const auto gt_view = ProjectGtHand(gt_joints, gt.hand_mesh, dense.cameras.at(image.camera_id),
                                       rec_from_gt_world);
    if (gt_view) views.push_back(ScoreKeypoints2d(image.name, *gt_view, found->second, gt.side));
  }
  return Keypoints2dToJson(views, num_views);
}

// The textured mesh (moved into the GT frame) re-rendered from every GT camera and compared with
// the ingested photo (WS/images, display orientation as the GT) on the hand pixels: the GT mask
// when the GT has masks/<stem>.png, else the pixels that hit the GT hand mesh.
Json EvaluateTexture(const fs::path& workspace, const GroundTruth& gt, const Sim3& gt_from_rec) {
  const TriangleMesh mesh = ReadPlyMesh(workspace / "mesh" / "hand.ply");
  TexturedMesh textured{
      Transformed(gt_from_rec, mesh.vertices), mesh.faces,
      ReadCornerUvsFile(workspace / "texture" / "uv.bin"),
      cv::imread((workspace / "texture" / "atlas.png").string(), cv::IMREAD_COLOR)};
  if (textured.atlas.empty())
    throw Error("cannot read " + (workspace / "texture" / "atlas.png").string());
  if (textured.corner_uvs.size() != 3 * textured.faces.size())
    return Missing("texture/uv.bin does not match mesh/hand.ply (re-run the texture stage)");
  std::set<std::string> held_out;
  const fs::path info = workspace / "texture" / "texture.json";
  if (fs::exists(info))
    for (const auto& name : ReadJson(info).value("held_out_images", Json::array()))
      held_out.insert(ImageStem(name.get<std::string>()));
  const RayCaster rec_caster(textured.vertices, textured.faces);
  const RayCaster gt_caster(gt.hand_mesh.vertices, gt.hand_mesh.faces);
  std::vector<ViewTextureScore> scores;
  int gt_masks = 0;
  for (const auto& [id, gt_image] : gt.model.images) {
    const fs::path photo_path = workspace / "images" / gt_image.name;
    if (!fs::exists(photo_path)) continue;
    const cv::Mat photo = ReadImage(photo_path);
    const Camera camera = ScaledToImage(gt.model.cameras.at(gt_image.camera_id), photo.size());
    const Rigid3d pose = PoseOf(gt_image);
    const std::string stem = ImageStem(gt_image.name);
    cv::Mat hand;
    const fs::path mask_path = gt.dir / "masks" / (stem + ".png");
    if (fs::exists(mask_path)) {
      hand = ReadGtMask(mask_path, photo.size());
      ++gt_masks;
    } else {
      hand = RenderCoverage(gt_caster, camera, pose);
    }
    cv::Mat covered;
    const cv::Mat rendered = RenderTexturedMesh(textured, rec_caster, camera, pose, hand, &covered);
    ViewTextureScore score = ScoreView(photo, rendered, covered, hand);
    score.name = gt_image.name;
    score.held_out = held_out.count(stem) > 0;
    scores.push_back(score);
  }
  if (scores.empty()) return Missing("no photo in WS/images matches a GT image");
  Json json = TextureScoresToJson(scores);
  json["hand_pixels_from"] = gt_masks == static_cast<int>(scores.size()) ? "gt masks" : "gt mesh";
  // The same from the reconstructed cameras against the undistorted photos (dense/): without the
  // pose and alignment errors, what the texture itself loses. Hand pixels: those that hit the GT
  // hand mesh seen by the GT camera (including its forearm stub under the sleeve).
  const SparseModel dense = ReadSparseModel(workspace / "dense" / "sparse");
  const RayCaster own_caster(mesh.vertices, mesh.faces);
  TexturedMesh own = textured;
  own.vertices = mesh.vertices;
  std::vector<ViewTextureScore> own_scores;
  for (const ImagePair& pair : MatchImagesByStem(dense, gt.model)) {
    const Image& image = dense.images.at(pair.rec_image_id);
    const Image& gt_image = gt.model.images.at(pair.gt_image_id);
    const cv::Mat photo = ReadImage(workspace / "dense" / "images" / image.name);
    const Camera& camera = dense.cameras.at(image.camera_id);
    const cv::Mat gt_hand = RenderCoverage(
        gt_caster, ScaledToImage(gt.model.cameras.at(gt_image.camera_id), photo.size()),
        PoseOf(gt_image));
    cv::Mat covered;
    const cv::Mat rendered =
        RenderTexturedMesh(own, own_caster, camera, PoseOf(image), gt_hand, &covered);
    ViewTextureScore score = ScoreView(photo, rendered, covered, gt_hand);
    score.name = image.name;
    score.held_out = held_out.count(ImageStem(image.name)) > 0;
    own_scores.push_back(score);
  }
  if (!own_scores.empty()) {
    Json own_json = TextureScoresToJson(own_scores);
    own_json.erase("per_view");
    json["reconstructed_cameras"] = own_json;
  }
  return json;
}

Json StagesToJson(const Json& stages) {
  Json json = Json::object();
  for (const auto& [name, record] : stages.items()) {
    json[name] = {{"status", record.value("status", "")},
                  {"duration_s", record.value("duration_s", 0.0)},
                  {"peak_rss_mb", record.value("peak_rss_mb", 0.0)}};
  }
  return json;
}

// Runs `evaluate` when `not_done` is empty, else reports the reason; logs the section.
template <typename F>
Json Section(const char* name, const std::string& not_done, F evaluate) {
  if (!not_done.empty()) {
    spdlog::info("eval {:<9} missing: {}", name, not_done);
    return Missing(not_done);
  }
  spdlog::info("eval {:<9} ...", name);
  return evaluate();
}

}  // namespace

Json EvaluateWorkspace(const fs::path& workspace, const fs::path& gt_dir, const fs::path& mesh_file,
                       const std::vector<std::string>& only) {
  const Json stages = LoadStages(workspace);
  const GroundTruth gt = LoadGroundTruth(gt_dir);
  Json report = {{"version", 1},
                 {"workspace", workspace.string()},
                 {"ground_truth", gt_dir.string()},
                 {"stages", StagesToJson(stages)}};
  std::optional<Alignment> alignment;
  std::string no_alignment = NotDone(stages, {"sfm"});
  SparseModel rec;
  if (no_alignment.empty()) {
    rec = ReadSparseModel(workspace / "sparse");
    try {
      alignment = AlignToGroundTruth(rec, gt.model);
    } catch (const Error& e) {
      no_alignment = std::string("alignment failed: ") + e.what() + ": " + e.why();
    }
  }
  report["alignment"] = alignment ? AlignmentToJson(*alignment) : Missing(no_alignment);
  report["sfm"] =
      alignment ? ToJson(ComputeSfmMetrics(rec, gt.model, *alignment)) : Missing(no_alignment);
  // Every other section needs the alignment first, then its own stages.
  auto needs = [&](std::initializer_list<const char*> names) {
    return alignment ? NotDone(stages, names) : no_alignment;
  };
  const Sim3 gt_from_rec = alignment ? alignment->gt_from_rec : Sim3{};
  auto add = [&](const char* name, const std::string& not_done, auto evaluate) {
    HR_CHECK(std::find_if(kEvalSections.begin(), kEvalSections.end(), [&](const char* s) {
               return std::string_view(s) == name;
             }) != kEvalSections.end());
    if (only.empty() || std::find(only.begin(), only.end(), name) != only.end())
      report[name] = Section(name, not_done, evaluate);
  };
  add("depth", needs({"undistort", "mvs"}),
      [&] { return EvaluateDepth(workspace, gt, gt_from_rec); });
  add("fused", needs({"fusion"}), [&] { return EvaluateFused(workspace, gt, gt_from_rec); });
  add("mesh", needs({"mesh"}), [&] {
    return EvaluateMesh(workspace, mesh_file.empty() ? workspace / "mesh" / "hand.ply" : mesh_file,
                        gt, gt_from_rec);
  });
  add("keypoints2d", needs({"undistort", "keypoints2d"}),
      [&] { return EvaluateKeypoints2d(workspace, gt, gt_from_rec); });
  add("joints", needs({"keypoints3d"}),
      [&] { return EvaluateJoints(workspace / "keypoints" / "joints3d.json", gt, gt_from_rec); });
  add("skeleton", needs({"skeleton"}),
      [&] { return EvaluateJoints(workspace / "rig" / "skeleton.json", gt, gt_from_rec); });
  add("masks", needs({"segment"}),
      [&] { return EvaluateMasksBeyondCut(workspace, gt, gt_from_rec); });
  add("texture", needs({"mesh", "texture"}),
      [&] { return EvaluateTexture(workspace, gt, gt_from_rec); });
  return report;
}

namespace {

std::string FormatValue(const Json& value) {
  if (value.is_number_integer() || value.is_number_unsigned()) return value.dump();
  if (value.is_number_float()) return fmt::format("{:.4g}", value.get<double>());
  if (value.is_string()) return value.get<std::string>();
  return value.dump();  // bools, arrays
}

// One "  key.sub   value" line per leaf of a section.
void FormatLeaves(const Json& json, const std::string& prefix, std::string* out) {
  for (const auto& [key, value] : json.items()) {
    const std::string name = prefix.empty() ? key : prefix + "." + key;
    if (value.is_object()) {
      FormatLeaves(value, name, out);
    } else {
      *out += fmt::format("  {:<36} {}\n", name, FormatValue(value));
    }
  }
}

}  // namespace

std::string FormatEvalReport(const Json& report) {
  std::string out = fmt::format("handrig eval: {} against {}\n", report.value("workspace", ""),
                                report.value("ground_truth", ""));
  std::vector<const char*> sections = {"alignment", "sfm"};
  sections.insert(sections.end(), kEvalSections.begin(), kEvalSections.end());
  for (const char* section : sections) {
    out += fmt::format("\n{}\n", section);
    if (!report.contains(section)) {
      out += "  (not in the report)\n";
    } else if (report[section].contains("missing") && report[section].size() == 1) {
      out += "  missing: " + report[section]["missing"].get<std::string>() + "\n";
    } else {
      FormatLeaves(report[section], "", &out);
    }
  }
  out += fmt::format("\n{:<13} {:<8} {:>10} {:>12}\n", "stage", "status", "time [s]", "peak [MB]");
  if (report.contains("stages")) {
    for (const auto& [name, s] : report["stages"].items()) {
      out += fmt::format("{:<13} {:<8} {:>10.1f} {:>12.0f}\n", name, s.value("status", ""),
                         s.value("duration_s", 0.0), s.value("peak_rss_mb", 0.0));
    }
  }
  return out;
}

}  // namespace handrig
