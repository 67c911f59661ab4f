#include "handrig/colmap/colmap.h"

namespace handrig {

void FeaturesOptions::Describe(Fields& f) {
  f("max_num_features", max_num_features, "SIFT features kept per image");
  f("peak_threshold", peak_threshold, "SIFT DoG peak threshold (lower finds more on skin)");
  f("first_octave", first_octave, "-1 upsamples the image once: more features on small images");
  f("domain_size_pooling", domain_size_pooling, "DSP-SIFT: better matches, much slower on the CPU");
  f("estimate_affine_shape", estimate_affine_shape, "affine-covariant SIFT: slower");
}

void FeaturesOptions::Check() const {
  Require(max_num_features >= 100, "features.max_num_features", ">= 100");
  Require(peak_threshold > 0 && peak_threshold < 0.1, "features.peak_threshold", "in (0, 0.1)");
  Require(first_octave >= -1 && first_octave <= 2, "features.first_octave", "in [-1, 2]");
}

void MatchingOptions::Describe(Fields& f) {
  f("method", method, "auto: exhaustive up to exhaustive_max_images, else sequential");
  f("exhaustive_max_images", exhaustive_max_images, "auto switches to sequential above this");
  f("sequential_overlap", sequential_overlap, "sequential: match each image with this many next");
  f("guided_matching", guided_matching,
    "re-match guided by the two-view geometry (COLMAP's matcher: not reproducible)");
  f("max_ratio", max_ratio, "Lowe's ratio test");
  f("min_num_inliers", min_num_inliers, "two-view geometries with fewer inliers are dropped");
}

void MatchingOptions::Check() const {
  Require(exhaustive_max_images >= 2, "matching.exhaustive_max_images", ">= 2");
  Require(sequential_overlap >= 1, "matching.sequential_overlap", ">= 1");
  Require(max_ratio > 0 && max_ratio <= 1, "matching.max_ratio", "in (0, 1]");
  Require(min_num_inliers >= 8, "matching.min_num_inliers", ">= 8");
}

void SfmOptions::Describe(Fields& f) {
  f("mapper", mapper, "incremental: colmap mapper; global: handrig's global mapper");
  f("min_registered_fraction", min_registered_fraction, "fail when fewer images register");
  f("init_min_num_inliers", init_min_num_inliers, "inliers needed for the initial pair");
  f("init_min_tri_angle", init_min_tri_angle, "triangulation angle for the initial pair, degrees");
  f("abs_pose_min_num_inliers", abs_pose_min_num_inliers, "inliers needed to register an image");
  f("refine_principal_point", refine_principal_point, "refine the principal point in BA");
  f("fix_intrinsics_while_mapping", fix_intrinsics_while_mapping,
    "keep the EXIF focal fixed while mapping; refine it in a final bundle adjustment");
}

void SfmOptions::Check() const {
  Require(min_registered_fraction > 0 && min_registered_fraction <= 1,
          "sfm.min_registered_fraction", "in (0, 1]");
  Require(init_min_num_inliers >= 10, "sfm.init_min_num_inliers", ">= 10");
  Require(init_min_tri_angle > 0 && init_min_tri_angle < 60, "sfm.init_min_tri_angle",
          "in (0, 60) degrees");
  Require(abs_pose_min_num_inliers >= 6, "sfm.abs_pose_min_num_inliers", ">= 6");
}

void UndistortOptions::Describe(Fields& f) {
  f("max_image_size", max_image_size, "longest side of the undistorted images, px");
}

void UndistortOptions::Check() const {
  Require(max_image_size >= 256, "undistort.max_image_size", ">= 256 px");
}

void FusionOptions::Describe(Fields& f) {
  f("input_type", input_type, "depth maps to fuse: geometric (filtered) or photometric");
  f("min_num_pixels", min_num_pixels, "views that must agree on a fused point");
  f("max_reproj_error", max_reproj_error, "px");
  f("max_depth_error", max_depth_error, "relative depth difference");
  f("max_normal_error", max_normal_error, "degrees");
}

void FusionOptions::Check() const {
  Require(min_num_pixels >= 1, "fusion.min_num_pixels", ">= 1");
  Require(max_reproj_error > 0, "fusion.max_reproj_error", "> 0 px");
  Require(max_depth_error > 0 && max_depth_error < 1, "fusion.max_depth_error", "in (0, 1)");
  Require(max_normal_error > 0 && max_normal_error <= 180, "fusion.max_normal_error",
          "in (0, 180] degrees");
}

}  // namespace handrig
