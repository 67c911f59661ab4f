#pragma once
// Camera pose accuracy of a sparse model after alignment to the ground truth.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "handrig/eval/alignment.h"
#include "handrig/eval/stats.h"
#include "handrig/io/colmap_model.h"

namespace handrig {

// A full camera ring of the ground truth: views in capture order that go once around the hand at
// one elevation. A mapper that duplicates structure when it closes the loop places the ring's
// first and last views (neighbours on the ring, far apart in the capture) inconsistently.
struct CameraRing {
  std::vector<uint32_t> gt_image_ids;  // in capture order
};

// The full rings of a synthetic capture's GT model (handrig synth puts its views on rings, one
// after the other, each in azimuth order; world z is up). Images are taken in the order of their
// names (capture order), the rings' common centre is the point nearest to all optical axes, and
// the order is cut where the elevation about it jumps by more than max_elevation_step_deg. A run
// of at least 4 views is a full ring when its azimuth steps, the closing step from the last view
// back to the first included, all turn the same way, none exceeds 120 deg, and they add up to
// one turn. A capture that is no ring (a real one, an arc) has none.
std::vector<CameraRing> FindCameraRings(const SparseModel& gt, double max_elevation_step_deg = 10);

// Centre errors (after the alignment) of a ring's first and last views; absent when not
// registered.
struct RingClosure {
  std::string first_image, last_image;  // GT names
  int views = 0;
  std::optional<double> first_centre_error_m, last_centre_error_m;
};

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
  std::vector<RingClosure> rings;  // one per full ring of the GT (FindCameraRings)
  // Largest centre error of the rings' first and last views, metres; absent without a ring, or
  // when a ring's first or last view is not registered (closure_unregistered_views counts them).
  std::optional<double> max_ring_closure_error_m;
  int closure_unregistered_views = 0;
};

SfmMetrics ComputeSfmMetrics(const SparseModel& rec, const SparseModel& gt,
                             const Alignment& alignment);

// Keys: gt_images, registered_images, registered_fraction, rotation_error_deg {median_deg,
// max_deg, mean_deg}, centre_error_mm {median_mm, max_mm, mean_mm}, mean_reprojection_error_px,
// mean_track_length, num_points3d, ring_closure {rings: [{first_image, last_image, views,
// first_centre_error_mm, last_centre_error_mm}], max_centre_error_mm, unregistered_views} (errors
// null when absent).
nlohmann::json ToJson(const SfmMetrics& metrics);

}  // namespace handrig
