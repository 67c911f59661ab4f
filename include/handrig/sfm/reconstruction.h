#pragma once
// The global mapper's working model and the steps that refine it: bundle adjustment (Ceres),
// multi-view triangulation of tracks, filtering of observations by reprojection error and of
// points by triangulation angle, and the conversion to a COLMAP SparseModel.
//
// Frames and units as io/colmap_model.h: poses are cam_from_world, pixels with the centre of the
// top-left pixel at (0.5, 0.5), camera parameters in COLMAP's order.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <vector>

#include "handrig/geometry/camera.h"
#include "handrig/io/colmap_model.h"
#include "handrig/sfm/database.h"
#include "handrig/sfm/tracks.h"

namespace handrig {

struct SfmPoint {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Track track;  // the observations that belong to the point (after filtering)
};

struct Reconstruction {
  std::map<uint32_t, Camera> cameras;
  std::map<uint32_t, Rigid3d> poses;  // registered images: cam_from_world
  std::vector<SfmPoint> points;
  const std::map<uint32_t, DbImage>* images = nullptr;  // keypoints and camera ids (not owned)

  const Camera& CameraOf(uint32_t image_id) const;
  const Eigen::Vector2d& Keypoint(const TrackObservation& o) const;
};

struct BundleAdjustmentOptions {
  bool refine_focal = true;
  bool refine_distortion = true;  // the radial coefficients of the model
  bool refine_principal_point = false;
  double huber_px = 1;  // Huber loss scale on the reprojection residual, pixels
  int max_iterations = 50;
};

struct BundleAdjustmentReport {
  double initial_rms_px = 0, final_rms_px = 0;  // RMS of the residuals before / after
  int iterations = 0;
  bool usable = false;
};

// Refines poses, points and (per options) intrinsics. The pose of the image with the most
// observations is held fixed (gauge); the scale stays free.
BundleAdjustmentReport BundleAdjust(const BundleAdjustmentOptions& options, Reconstruction* recon);

// Reprojection error of one observation, pixels; +inf when the point is behind the camera.
double ReprojectionErrorPx(const Reconstruction& recon, const Eigen::Vector3d& xyz,
                           const TrackObservation& o);

struct TriangulationOptions {
  double max_reprojection_px = 4;  // observations reprojecting worse are left out of the point
  double min_angle_deg = 1.5;      // largest angle between the point's rays must reach this
  int min_observations = 2;
};

// Triangulates every track over its registered images (linear DLT, then observation culling by
// reprojection error, re-solved until stable), replacing recon->points. Returns the number of
// points.
int TriangulateTracks(const std::vector<Track>& tracks, const TriangulationOptions& options,
                      Reconstruction* recon);

// Removes observations that reproject worse than max_reprojection_px, then points with fewer
// than min_observations or a largest triangulation angle below min_angle_deg. Returns how many
// observations were removed.
int FilterPoints(const TriangulationOptions& options, Reconstruction* recon);

struct LocalisationOptions {
  double max_reprojection_px = 4;  // a correspondence agreeing worse is an outlier
  int min_inliers = 20;            // fewer agreeing correspondences: the image stays unregistered
  int ransac_iterations = 1000;    // two-point samples
  unsigned seed = 1;
};

// Registers image `image_id` with the given rotation (cam_from_world, e.g. the averaged global
// rotation) and the camera centre on which most of its 2D-3D correspondences agree: those between
// its keypoints and the reconstruction's points, linked through `tracks` (a point belongs to the
// track that holds one of its observations). Two-point RANSAC on the linear constraint that the
// point lies on the keypoint's ray, (I - d d^T)(X - c) = 0, inliers by reprojection error, then
// least squares on the inliers. Adds no observation (re-triangulate afterwards). Returns the
// number of inliers; the image is left unregistered when it is below min_inliers.
int LocaliseWithKnownRotation(const std::vector<Track>& tracks, uint32_t image_id,
                              const Eigen::Matrix3d& rotation, const LocalisationOptions& options,
                              Reconstruction* recon);

// Mean reprojection error over all observations, pixels.
double MeanReprojectionErrorPx(const Reconstruction& recon);

// Number of point observations in each registered image.
std::map<uint32_t, int> ObservationsPerImage(const Reconstruction& recon);

// COLMAP model: every keypoint of each registered image as a 2D point; point errors are the mean
// reprojection errors; colours are left black (the caller may colour them from the images).
SparseModel ToSparseModel(const Reconstruction& recon);

}  // namespace handrig
