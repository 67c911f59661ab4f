#pragma once
// Hand isolation: the hand's points out of a fused MVS cloud (table, backdrop, room and forearm
// removed), and a hand mask per view.
//
// How the stage wrapper calls it (pipeline/, not part of this module):
//
//   SegmentOptions options = ...;  options.Check();
//   PointCloud cloud = ReadPlyPointCloud(WS / "dense/fused.ply");
//   auto vis = ReadPointVisibility(WS / "dense/fused.ply.vis");       // or {} when absent
//   std::vector<SegmentView> views = ...;   // dense/sparse cameras + poses, in the order of the
//                                           // dense workspace's image list (= the .vis indices)
//   std::optional<HandJoints3d> joints = ...;                        // keypoints/joints3d.json
//   SegmentResult r = SegmentHandPoints({cloud, vis, views, joints, metres_per_unit}, options);
//   WritePlyPointCloud(tmp / "hand_points.ply", r.hand_points);      // + r.hand_visibility
//   HandMasker masker(r, options, metres_per_unit);
//   for each view v (ParallelFor is fine, Mask() is thread-safe):
//     HandMask m = masker.Mask(views[v], image_bgr, depth_map, keypoints2d_px);
//     cv::imwrite(tmp / "masks" / (stem + ".png"), m.mask);  r.summary.masks.push_back(m.stats);
//
// Frames and units: everything 3D is in the cloud's world frame and units; `metres_per_unit`
// converts the millimetre options (1 for a metric reconstruction). Poses are cam_from_world
// (geometry/camera.h), pixels have their centre at +0.5.
//
// Algorithm (SegmentHandPoints):
//  1. RANSAC planes: up to max_planes dominant planes (each >= plane_min_fraction of the
//     remaining points); a plane's normal is turned toward the cameras. Points within
//     plane_distance_mm of a plane, and points behind it (the side away from the cameras), go.
//     A plane that contains most of the joints' seed points is the hand, not a table: rejected.
//  2. Seeds: points within seed_radius_mm of the 20 bones (capsules between joints).
//  3. Euclidean connected components (radius cluster_radius_mm, nanoflann kd-tree) grown from
//     the seeds, but not farther than max_grow_mm from the bones, or wrist_grow_mm from the
//     stretch of forearm between the wrist joint and the wrist cut (the wrist is wider than a
//     finger's reach: its sides would go).
//  4. Colour: a Gaussian on the chroma (YCrCb Cr, Cb) of the seed points; points farther than
//     colour_max_sigma (Mahalanobis) go, except on the distal finger segments (nails are paler).
//  5. Wrist cut: points more than wrist_cut_mm proximal to the wrist joint along the hand axis
//     (wrist -> middle-finger MCP) go. Then 3. again, so that cut-off islands go too.
// Without joints (fallback, documented, warned): no seeds, no colour model, no wrist cut; the
// hand is the largest connected component left after the planes.
//
// Errors: InputError for bad options; Error when the cloud is empty or fewer than
// min_hand_points remain.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "handrig/core/hand_joints.h"
#include "handrig/core/options.h"
#include "handrig/geometry/camera.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/hand_joints3d.h"
#include "handrig/io/ply.h"

namespace handrig {

// One camera of the dense workspace.
struct SegmentView {
  std::string name;  // image name
  Camera camera;     // any model of geometry/camera.h (undistorted PINHOLE in the workspace)
  Rigid3d cam_from_world;
};

// When HandMasker runs GrabCut. With exact depth (tests: samples/hand24's GT rendered) the depth
// silhouette alone has IoU 0.99 and GrabCut (drawn by shadows) lowers it to 0.96. MVS depth
// bleeds the hand's depth a pixel or two onto the table at the silhouette, and there GrabCut
// wins: median IoU on the bench's captures (wrist_grow_mm 45) without -> with GrabCut: spread25
// 0.921 -> 0.950, spread50 0.948 -> 0.963, spread100 0.945 -> 0.962, curl50 0.926 -> 0.947.
// Without depth the point splats are coarse and GrabCut helps too.
enum class MaskRefine { kNever, kWithoutDepth, kAlways };
template <>
struct EnumNames<MaskRefine> {
  static constexpr std::array<std::pair<MaskRefine, const char*>, 3> kNames{
      {{MaskRefine::kNever, "never"},
       {MaskRefine::kWithoutDepth, "without_depth"},
       {MaskRefine::kAlways, "always"}}};
};

struct SegmentOptions {
  int max_planes = 3;               // dominant planes removed at most (table, backdrop, wall)
  double plane_distance_mm = 2.0;   // RANSAC inlier distance; points this close to a plane go
  double plane_min_fraction = 0.1;  // a plane needs this share of the remaining points
  int ransac_iterations = 300;      // RANSAC hypotheses per plane
  double seed_radius_mm = 12;       // seed capsule radius around each bone
  double cluster_radius_mm = 2.5;   // neighbour distance of the connected components
  double max_grow_mm = 30;          // components do not grow farther than this from the bones
  // ... nor farther than this from the wrist -> cut axis (adult wrists are up to ~70 mm wide and
  // ~45 mm thick, and the detected wrist joint is not always on their axis).
  double wrist_grow_mm = 45;
  double colour_max_sigma = 4;        // colour outlier limit, Mahalanobis distance on chroma
  double wrist_cut_mm = 30;           // cut plane this far proximal to the wrist joint
  double min_joint_confidence = 0.3;  // joints below this confidence are ignored
  int min_hand_points = 1000;         // fewer hand points is a failure
  // Masks (HandMasker).
  // A depth pixel is hand when it is this close to a hand point. The sides of the palm and the
  // fingers, seen at grazing angles, have depth but few fused points (fusion wants 3 views to
  // agree): their depth pixels lie 3-6 mm from the nearest one.
  double mask_point_distance_mm = 6;
  int mask_close_px = 2;              // morphological closing radius, px (larger bridges fingers)
  MaskRefine grabcut = MaskRefine::kAlways;  // when GrabCut refines the border
  int grabcut_iterations = 3;                // GrabCut iterations
  int grabcut_band_px = 3;  // GrabCut decides only within this band around the border
  // ... and also, out to this distance, where the depth map has no value: the lower side of a
  // finger or the palm, seen at a grazing angle, often has no depth, and there only the colour
  // can tell skin from table; where the depth shows the table, the border stays.
  // Measured with mask_point_distance_mm 3 -> 6, this 0 -> 12 and the wrist cut in step 2 (bench
  // captures at 45b4367, the segment and mesh stages again on the same MVS output): mask IoU
  // median spread25 0.922 -> 0.953, curl50 0.947 -> 0.967, flat25L 0.961 -> 0.977 (recall +2.2
  // to +4.2 points, precision -0.4 to -1.1). The wider masks carve the mesh less: its
  // completeness mean improves (1.074 -> 0.986, 2.373 -> 1.907, 1.051 -> 1.024 mm) and its
  // accuracy mean worsens on two (1.317 -> 1.274, 2.152 -> 2.477, 1.158 -> 1.196 mm; F@1 0.635
  // -> 0.674, 0.565 -> 0.550, 0.623 -> 0.627): the tight masks had carved the Poisson fill of
  // the shadowed gaps under curled fingers together with the hand's lower sides.
  int grabcut_unseen_band_px = 12;

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming the bad option
};

// What SegmentHandPoints reads. References must outlive the call.
struct SegmentInput {
  const PointCloud& cloud;                               // positions; normals/colours optional
  const std::vector<std::vector<uint32_t>>& visibility;  // per point view indices, or empty
  const std::vector<SegmentView>& views;                 // may be empty (no "behind" test)
  std::optional<HandJoints3d> joints;                    // empty: fallback (see above)
  double metres_per_unit = 1;
};

// n . x = offset; for removed planes n is unit and points toward the cameras.
struct Plane3 {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0;
  double SignedDistance(const Eigen::Vector3d& x) const { return normal.dot(x) - offset; }
};

struct MaskStats {
  std::string name;
  int area_px = 0;      // hand pixels
  double fraction = 0;  // of the image
  bool used_keypoints = false;
  bool used_depth = false;
  bool refined = false;  // GrabCut ran
};

struct SegmentSummary {
  size_t input_points = 0;
  size_t plane_points = 0;  // within plane_distance of a removed plane
  size_t behind_plane_points = 0;
  size_t seed_points = 0;
  size_t component_points = 0;  // after growing from the seeds (or the largest component)
  size_t colour_rejected = 0;
  size_t wrist_cut_points = 0;
  size_t hand_points = 0;  // output
  int num_planes = 0;
  bool used_joints = false;      // false: largest-component fallback
  std::vector<MaskStats> masks;  // filled by the caller from HandMasker::Mask
  std::vector<std::string> warnings;
  double seconds = 0;
};
nlohmann::json ToJson(const SegmentSummary& summary);

struct SegmentResult {
  std::vector<uint32_t> hand_indices;                  // into the input cloud, ascending
  PointCloud hand_points;                              // the input's points at hand_indices
  std::vector<std::vector<uint32_t>> hand_visibility;  // same order; empty if input had none
  std::vector<Plane3> planes;                          // removed planes
  // The wrist cut: normal points distally (into the hand); points with SignedDistance < 0 were
  // cut. Empty without joints.
  std::optional<Plane3> wrist_cut;
  SegmentSummary summary;
};

SegmentResult SegmentHandPoints(const SegmentInput& input, const SegmentOptions& options);

// The wrist cut plane of SegmentHandPoints for these joints (normal distal).
Plane3 WristCutPlane(const HandJoints3d& joints, double wrist_cut_mm, double metres_per_unit);

struct HandMask {
  cv::Mat mask;  // CV_8UC1, the camera's size, 255 hand / 0 not
  MaskStats stats;
};

// Per-view hand masks from the isolated hand points. Thread-safe after construction.
//  1. hand points projected into the view: where the depth map has no value (or there is no
//     depth map) each is splatted as a disc of its footprint;
//  2. depth (optional): every depth pixel whose back-projected point is within
//     mask_point_distance_mm of a hand point, not on or behind a removed plane and not proximal
//     to the wrist cut;
//  3. the connected components that contain a 2D keypoint (else the largest), holes closed;
//  4. GrabCut (with the image; see MaskRefine) decides the pixels within grabcut_band_px of the
//     border, and those without depth within grabcut_unseen_band_px of it.
class HandMasker {
 public:
  // From SegmentHandPoints' result (referenced only during construction): its hand points, its
  // planes (depth pixels on or behind them are never hand: the table right under a finger is
  // within mask_point_distance_mm of it) and its wrist cut (depth pixels proximal to it are
  // never hand: the forearm next to the cut is within that distance of the hand's last points).
  HandMasker(const SegmentResult& segmented, const SegmentOptions& options, double metres_per_unit);
  ~HandMasker();
  HandMasker(const HandMasker&) = delete;
  HandMasker& operator=(const HandMasker&) = delete;

  // image: CV_8UC3 BGR of the camera's size, or empty (no GrabCut). depth: 1 channel of the
  // camera's size (z-depth, model units, <= 0 invalid), or empty. keypoints_px: 2D hand keypoints
  // in pixels (any number, may be empty).
  HandMask Mask(const SegmentView& view, const cv::Mat& image, const FloatMap& depth,
                const std::vector<Eigen::Vector2d>& keypoints_px) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handrig
