#pragma once
// The part of a COLMAP 3.8 database (SQLite) that the global mapper needs, as plain data: cameras
// with their priors, images with their SIFT keypoint positions, and the verified two-view
// geometries with their inlier matches.
//
// Layout (COLMAP's): a pair is stored once under pair_id = image_id1 * 2147483647 + image_id2 with
// image_id1 < image_id2; blobs are row-major (keypoints: float32 rows x {2, 4, 6}, x y first;
// matches: uint32 rows x 2; F, E, H: float64 3x3). Keypoints are in pixels of the image as
// stored, centre of the top-left pixel at (0.5, 0.5). F maps image-1 pixels to lines in image 2
// (x2^T F x1 = 0); E does the same for normalised (camera-ray) coordinates.
//
// The reader lives in the sfm module (not next to src/colmap/database.cpp) because its structs are
// the sfm algorithms' input and modules may not include each other.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "handrig/io/colmap_model.h"
#include "handrig/sfm/feature_matching.h"

namespace handrig {

// COLMAP's TwoViewGeometry::ConfigurationType.
enum class TwoViewConfig : int {
  kUndefined = 0,
  kDegenerate = 1,
  kCalibrated = 2,
  kUncalibrated = 3,
  kPlanar = 4,
  kPanoramic = 5,
  kPlanarOrPanoramic = 6,
  kWatermark = 7,
  kMultiple = 8,
};

struct DbImage {
  uint32_t image_id = 0;
  uint32_t camera_id = 0;
  std::string name;
  std::vector<Eigen::Vector2d> keypoints;  // pixels, index = COLMAP point2D index
};

struct DbTwoViewGeometry {
  uint32_t image_id1 = 0, image_id2 = 0;  // image_id1 < image_id2
  TwoViewConfig config = TwoViewConfig::kUndefined;
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();  // zero when not stored
  Eigen::Matrix3d E = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  std::vector<std::pair<uint32_t, uint32_t>> inliers;  // (keypoint in image 1, keypoint in image 2)
};

struct MatchDatabase {
  // camera id -> camera (COLMAP params; SIMPLE_RADIAL etc. as in io/colmap_model.h)
  std::map<uint32_t, Camera> cameras;
  std::map<uint32_t, bool> prior_focal;  // camera id -> the focal length is a trusted prior
  std::map<uint32_t, DbImage> images;    // image id -> image
  std::vector<DbTwoViewGeometry> pairs;  // verified pairs with at least one inlier
};

int64_t PairId(uint32_t image_id1, uint32_t image_id2);  // order-independent, as COLMAP
std::pair<uint32_t, uint32_t> ImageIdsOfPair(int64_t pair_id);

// Reads cameras, images, keypoints and two-view geometries. Throws Error when the file is missing
// or is not a COLMAP database, when a blob has the wrong size, or when a camera model is not one
// handrig supports.
MatchDatabase ReadMatchDatabase(const std::filesystem::path& database);

// The SIFT descriptors of every image that has them, image id -> descriptors (uint8, 128 columns).
// Throws Error as ReadMatchDatabase, and when a blob's size does not fit its rows.
std::map<uint32_t, SiftDescriptors> ReadSiftDescriptors(const std::filesystem::path& database);
// Stores descriptors into an existing database (replacing an image's old ones).
void WriteSiftDescriptors(const std::filesystem::path& database,
                          const std::map<uint32_t, SiftDescriptors>& descriptors);

// Writes a new database with COLMAP 3.8's schema holding `data` (no descriptors, no raw matches
// beyond the inliers). Overwrites `database`. Used by tests and tools; COLMAP reads the result.
void WriteMatchDatabase(const std::filesystem::path& database, const MatchDatabase& data);

}  // namespace handrig
