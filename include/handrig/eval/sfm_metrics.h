#pragma once
// Camera pose accuracy of a sparse model after alignment to the ground truth.
#include <cstddef>
#include <nlohmann/json.hpp>

#include "handrig/eval/alignment.h"
#include "handrig/eval/stats.h"
#include "handrig/io/colmap_model.h"

namespace handrig {

struct SfmMetrics {
  int gt_images = 0;
  int registered_images = 0;       // reconstructed images that match a GT image by name
  double registered_fraction = 0;  // registered_images / gt_images
  // Per registered image: the angle of R_gt R_rec_aligned^T (degrees), and the distance between
  // the aligned reconstructed camera centre and the GT centre (metres).
  ErrorStats rotation_error_deg;
  ErrorStats centre_error_m;
  double mean_reprojection_error_px = 0;  // of the reconstructed model (SparseModel's definition)
  double mean_track_length = 0;
  size_t num_points = 0;
};

SfmMetrics ComputeSfmMetrics(const SparseModel& rec, const SparseModel& gt,
                             const Alignment& alignment);

// Keys: gt_images, registered_images, registered_fraction, rotation_error_deg {median_deg,
// max_deg, mean_deg}, centre_error_mm {median_mm, max_mm, mean_mm}, mean_reprojection_error_px,
// mean_track_length, num_points3d.
nlohmann::json ToJson(const SfmMetrics& metrics);

}  // namespace handrig
