#pragma once
// `handrig eval`: a workspace's results against a synthetic capture's ground truth.
//
// Ground truth (GT_DIR, as written by `handrig synth OUT` into OUT/gt): cameras.txt, images.txt,
// points3D.txt (COLMAP text, world frame in metres), hand_mesh.ply (metres), joints.json (21 joints
// in MediaPipe order, the format of eval/joint_metrics.h), depth/<stem>.bin (COLMAP depth format,
// z-depth in metres) and masks/<stem>.png (255 = hand), <stem> being the image name's stem.
//
// The reconstruction is aligned to the GT by a Sim3 from the camera centres of the images matched
// by stem (eval/alignment.h); every metric is in the GT frame, metres reported as millimetres.
// A section is computed only when the stages it needs are "done" in WS/manifest.json; otherwise
// it is {"missing": "<reason>"}, never zeros.
//
// Report keys (stable; units in the key names, fractions in [0, 1]):
//   version: 1; workspace, ground_truth: the paths given
//   alignment   (sfm): num_matched_images, num_inliers, inlier_threshold_mm, rms_inlier_error_mm,
//               scale (GT metres per model unit), rotation (3x3, row-major rows), translation_m
//   sfm         (sfm): see ToJson(SfmMetrics) in eval/sfm_metrics.h
//   depth       (mvs, undistort): see ToJson(DepthMetrics) in eval/depth_metrics.h, plus
//               depth_maps {"geometric": n, "photometric": n, "absent": n}
//   fused       (fusion): see ToJson(CloudComparison) in eval/surface_metrics.h, over the points
//               that the GT views (depth/ and masks/) do not show to be background
//               (SeenAsBackground: the table beside the fingers), plus num_seen_as_background
//               and background_views
//   mesh        (mesh): see ToJson(MeshComparison), plus "topology": ToJson(MeshTopology),
//               "finger_separation": ToJson(FingerSeparation) (eval/finger_separation.h),
//               "wrist_cut" (how the segment stage's cut was applied), "file" (the mesh
//               evaluated) and "by_sight": ToJson(SightSplitComparison) plus views and
//               on_surface_mm, the comparison split by what the GT views show (see
//               CompareMeshesBySight), or {"missing"} when the GT has no depth maps and masks
//   keypoints2d (undistort, keypoints2d): see Keypoints2dToJson in eval/keypoint2d_metrics.h
//   joints      (keypoints3d): see ToJson(JointMetrics) in eval/joint_metrics.h, plus "source",
//               "handedness" (left/right) and "handedness_correct" (against gt/joints.json)
//   skeleton    (skeleton): the same for rig/skeleton.json's joints
//   masks       (segment): see EvaluateMasks in eval/mask_metrics.h (IoU with the GT hand masks)
//   texture     (mesh, texture): see TextureScoresToJson in eval/texture_metrics.h, plus
//               hand_pixels_from ("gt masks" or "gt mesh"), reconstructed_cameras (the same
//               keys without per_view: rendered from dense/sparse against dense/images)
//   stages:     {<stage>: {status, duration_s, peak_rss_mb}} for every stage in the manifest
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace handrig {

// Throws InputError when the GT is unusable (missing cameras/images or hand mesh) or the workspace
// has no manifest; a done stage whose outputs cannot be read throws Error naming the file.
// `mesh_file`, when given, is evaluated in the mesh section instead of WS/mesh/hand.ply (another
// mesher's output from the same workspace, in the reconstruction's frame: the bench's anchor).
// `only`, when not empty, names the sections to evaluate (of kEvalSections; alignment and sfm are
// always there); the others are left out of the report.
nlohmann::json EvaluateWorkspace(const std::filesystem::path& workspace,
                                 const std::filesystem::path& gt_dir,
                                 const std::filesystem::path& mesh_file = {},
                                 const std::vector<std::string>& only = {});

// The sections after alignment and sfm, in the report's order.
inline constexpr std::array<const char*, 8> kEvalSections = {
    "depth", "fused", "mesh", "masks", "keypoints2d", "joints", "skeleton", "texture"};

// The report as a plain-text table, one line per metric, grouped by section.
std::string FormatEvalReport(const nlohmann::json& report);

}  // namespace handrig
