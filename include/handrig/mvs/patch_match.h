#pragma once
// The building blocks of PatchMatch stereo, exposed for tests and for reuse.
//
// Conventions: pixel coordinates as in geometry/camera.h (centre of the top-left pixel at
// (0.5, 0.5)); grey values in [0, 1]; a plane hypothesis in the reference camera frame is the set
// {X : n · X + d = 0} with unit normal n facing the camera, so d = -n · X > 0 for its points.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <vector>

#include "handrig/geometry/camera.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/depth_map.h"

namespace handrig {

// Bilateral support weight of a window sample: exp(-dg² / (2 σc²) - r² / (2 σs²)) with dg the grey
// difference to the window centre and r² its squared pixel distance from the centre.
float BilateralWeight(float grey_difference, float squared_distance, float sigma_colour,
                      float sigma_spatial);

// Weighted normalised cross-correlation of n samples (weights >= 0, need not sum to 1):
// Σw(a-ā)(b-b̄) / sqrt(Σw(a-ā)² Σw(b-b̄)²) with weighted means ā, b̄. Returns -1 (the worst) when
// either weighted variance is below kMinNccVariance (a flat patch says nothing).
inline constexpr float kMinNccVariance = 1e-6f;
float WeightedNcc(const float* a, const float* b, const float* weights, int n);

// The homography that maps reference pixels to source pixels for points on the plane (n, d) of the
// reference frame: H = K_src (R - t nᵀ / d) K_ref⁻¹ with (R, t) = src_from_ref. Pixel coordinates
// with the 0.5 convention on both sides (K as built from the PINHOLE parameters).
Eigen::Matrix3d PlaneHomography(const Eigen::Matrix3d& k_ref, const Eigen::Matrix3d& k_src,
                                const Rigid3d& src_from_ref, const Eigen::Vector3d& normal,
                                double plane_distance);

// K of a PINHOLE / SIMPLE_PINHOLE camera (HR_CHECKs the model).
Eigen::Matrix3d CalibrationMatrix(const Camera& camera);
Rigid3d CamFromWorld(const Image& image);

struct SourceView {
  uint32_t image_id = 0;
  int shared_points = 0;        // 3D points seen by both views
  double median_angle_deg = 0;  // median triangulation angle of the shared points
};

struct SourceSelection {
  int max_views = 5;
  double min_angle_deg = 2;   // candidates whose median triangulation angle is smaller are dropped
  double max_angle_deg = 60;  // ... and larger
  double optimal_angle_deg = 10;  // a pair of rays at this angle or more counts fully
};

// The source views of `ref_image_id`, best first, chosen greedily as in Goesele et al. (2007):
// among the images that share sparse points with the reference and whose median triangulation
// angle is in [min_angle_deg, max_angle_deg], each pick maximises the sum over its shared points
// of the product of min(1, (angle / optimal_angle)^2) with the reference and with every source
// picked before that sees the point. Small baselines, and sources beside one already picked,
// count little. At most max_views. Images for which `usable` (when given) is false are never
// picked, so they do not lower the scores of the others either (an image that is missing).
std::vector<SourceView> SelectSourceViews(
    const SparseModel& model, uint32_t ref_image_id, const SourceSelection& selection,
    const std::function<bool(uint32_t image_id)>& usable = nullptr);

struct DepthRange {
  double min = 0, max = 0;  // z-depth, model units
  int num_points = 0;       // sparse points the range came from
  bool valid() const { return min > 0 && max > min; }
};

// A pixel box [x0, x1) x [y0, y1) (columns, rows).
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  int area() const { return empty() ? 0 : (x1 - x0) * (y1 - y0); }
};

// The z-depths of the sparse points seen by the image: [p1 · (1 - margin), p99 · (1 + margin)]
// (percentiles 1 and 99). When `within` is not empty, only the points projecting into that box
// (camera pixels) count, provided there are at least kMinDepthRangePointsInBox of them (the far
// backdrop then does not widen the range of a hand ROI). Invalid (default) with fewer than 3
// points in front of the camera.
inline constexpr size_t kMinDepthRangePointsInBox = 20;
DepthRange ComputeDepthRange(const SparseModel& model, uint32_t image_id, double margin,
                             const PixelBox& within = {});

// First version of the hand region of interest, from the sparse points the image sees: the
// dominant plane of those points (RANSAC, tolerance 1 % of their median depth) is taken as the
// table; the hand points are those on the camera's side of it, between 3 tolerances and 0.3 median
// depths above it (a backdrop rises higher), projecting into the central 80 % of the image; the
// box of their projections (percentiles 2..98), widened by `margin` of its size on every side and
// clipped to the image. Falls back to the whole image with fewer than 30 points, no dominant
// plane (under a quarter of the points) or fewer than 10 hand points.
PixelBox ComputeHandRoi(const SparseModel& model, uint32_t image_id, double margin);

// Hand boxes for the views the 2D detector missed, from the views it did not: the sparse points
// observed inside the boxes of at least two views are hand points (`boxes`: image id -> box, camera
// pixels); HandBoxFromPoints projects them into another view and returns the box of the
// projections (percentiles 2..98), or an empty box when fewer than kMinHandBoxPoints project into
// the image.
inline constexpr size_t kMinHandBoxPoints = 10;
std::vector<uint64_t> HandPointsFromBoxes(const SparseModel& model,
                                          const std::map<uint32_t, PixelBox>& boxes);
PixelBox HandBoxFromPoints(const SparseModel& model, uint32_t image_id,
                           const std::vector<uint64_t>& hand_points);

// A camera with its pose, for map-level operations.
struct PosedView {
  Camera camera;  // PINHOLE / SIMPLE_PINHOLE, the size of its maps
  Rigid3d cam_from_world;
};

// Forward-backward reprojection error (px) of reference pixel (col, row) with depth `depth`
// through a source view's depth map: project into the source, read its depth at that pixel,
// back-project, reproject into the reference. Returns a negative value when the point falls outside
// the source map, behind it, or on an invalid source depth. `src_rel_depth_diff` (optional) gets
// |d_src_map - d_projected| / d_projected.
double ForwardBackwardError(const PosedView& ref, const PosedView& src, const FloatMap& src_depth,
                            int col, int row, double depth, double* src_rel_depth_diff = nullptr);

// Keeps a reference depth (and its normal) only when at least min_consistent_views sources agree:
// forward-backward error <= max_error_px, relative depth difference <= max_rel_diff and
// triangulation angle >= min_triangulation_angle_deg. Others
// are set to 0 in depth and normal (normal may be null). Returns the number of pixels zeroed.
struct GeometricFilterOptions {
  int min_consistent_views = 2;
  double max_error_px = 1;
  double max_rel_diff = 0.01;
  double min_triangulation_angle_deg = 0;  // a source counts only when the angle at the point
                                           // between the two viewing rays reaches this
};
int FilterByGeometricConsistency(const PosedView& ref, const std::vector<PosedView>& sources,
                                 const std::vector<const FloatMap*>& source_depths,
                                 const GeometricFilterOptions& options, FloatMap* depth,
                                 FloatMap* normal);

// Occlusion-edge filter. Near a depth discontinuity the support window straddles two surfaces
// and the better-textured one wins the whole window: on skin against a textured table the rim of
// a finger takes the table's depth (the background bleeds inward), and the table next to a finger
// may take the finger's (the foreground fattens). A valid pixel of depth d is zeroed (depth and
// normal, which may be null) when a valid pixel within far_radius px (square) is nearer than
// d / (1 + max_rel_jump) — it lies on the far side of an occlusion edge — or when a valid pixel
// within near_radius px is farther than d (1 + max_rel_jump) — the near side. A radius of 0
// disables that side. Returns the number of pixels zeroed.
struct EdgeFilterOptions {
  int far_radius = 0, near_radius = 0;  // px, at the map's resolution
  double max_rel_jump = 0.02;           // a depth step larger than this fraction is an edge
};
int RemoveOcclusionRims(const EdgeFilterOptions& options, FloatMap* depth, FloatMap* normal);

// Visibility filter (after Merrell et al. 2007, "Real-time visibility-based fusion of depth
// maps"). A depth d says that the pixel's ray is empty up to d. When another view's depth map
// holds a point on that ray nearer than d (1 - min_rel_gap), one of the two is wrong. When at
// least min_violations views hold such points, and they are more than min_share of the views
// that agree with d (a point within the gap), it is the reference depth: it is zeroed (depth, and
// normal when not null). A specular highlight is the case this is for: the mirror image of the
// light lies behind a convex surface (a nail, a finger's back), every view within the highlight's
// lobe matches it there, and only the views outside the lobe, which see the skin, disagree.
// `others`: the other views' valid depths as world points (WorldPoints). Returns the number of
// pixels zeroed.
struct FreeSpaceOptions {
  int min_violations = 2;      // views
  double min_rel_gap = 0.005;  // of the reference depth
  double min_share = 0.5;      // of the agreeing views
};
int RemoveFreeSpaceViolations(const PosedView& ref,
                              const std::vector<const std::vector<Eigen::Vector3f>*>& others,
                              const FreeSpaceOptions& options, FloatMap* depth, FloatMap* normal);
// The world points of a depth map's valid pixels (pixel centres), in row-major order.
std::vector<Eigen::Vector3f> WorldPoints(const PosedView& view, const FloatMap& depth);

// Speckle filter: zeroes the connected segments of valid pixels (4-neighbours whose depths differ
// by at most max_rel_diff of the smaller) with fewer than min_pixels pixels. Returns the number of
// pixels zeroed.
int RemoveSmallSegments(int min_pixels, double max_rel_diff, FloatMap* depth, FloatMap* normal);

}  // namespace handrig
