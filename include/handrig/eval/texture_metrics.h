#pragma once
// Texture evaluation: the textured mesh re-rendered from the ground-truth cameras and compared
// with the photos on the hand's pixels.
//
// Frames: the mesh is given in the GT world frame (the caller maps it with gt_from_rec); cameras
// are any model of geometry/camera.h (the GT's SIMPLE_RADIAL), poses cam_from_world. Rendering
// casts the undistorted ray of every pixel centre (+0.5) and samples the atlas bilinearly at the
// first hit's interpolated UV (glTF convention: (0, 0) top-left, v down; as texture/texture.h).
#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handrig/geometry/camera.h"
#include "handrig/geometry/raycast.h"

namespace handrig {

struct TexturedMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  std::vector<Eigen::Vector2f> corner_uvs;  // 3 per face
  cv::Mat atlas;                            // CV_8UC3 BGR
};

// The mesh seen by the camera, CV_8UC3 BGR; `covered` (CV_8UC1, 255 = the mesh is hit) is set.
// Only pixels where `region` (CV_8UC1 of the camera's size) is non-zero are cast; empty: all.
// `caster` must be built from mesh.vertices / mesh.faces.
cv::Mat RenderTexturedMesh(const TexturedMesh& mesh, const RayCaster& caster, const Camera& camera,
                           const Rigid3d& cam_from_world, const cv::Mat& region, cv::Mat* covered);

// 255 where the pixel centre's ray hits the mesh behind `caster` (the hand mask of a GT mesh).
cv::Mat RenderCoverage(const RayCaster& caster, const Camera& camera,
                       const Rigid3d& cam_from_world);

// texture/uv.bin (format documented in texture/texture.h; read here so that eval does not
// depend on the texture module). Throws Error naming the file when it is malformed.
std::vector<Eigen::Vector2f> ReadCornerUvsFile(const std::filesystem::path& path);

// One GT view: PSNR (dB) and SSIM over the interior hand pixels of the GT (hand, and so are their
// 8 neighbours: a silhouette pixel mixes hand and background in an anti-aliased photo) that the
// re-rendering covers; coverage = those pixels / the GT's interior hand pixels.
struct ViewTextureScore {
  std::string name;
  bool held_out = false;  // not used for texturing (texture.holdout_every)
  double psnr_db = 0, ssim = 0, coverage = 0;
  long hand_pixels = 0;
};

// Photo and re-rendering compared on `interior(hand) & covered`. Outside that mask the rendering is
// replaced by the photo, so that SSIM windows at the border see no background of ours.
ViewTextureScore ScoreView(const cv::Mat& photo, const cv::Mat& rendered, const cv::Mat& covered,
                           const cv::Mat& hand);

// Report keys: views_evaluated, psnr_db_median, psnr_db_min, ssim_mean, coverage_mean (texturing
// views), held_out {views, psnr_db_median, psnr_db_min, ssim_mean, coverage_mean} (present
// when views were held out), per_view [{name, held_out, psnr_db, ssim, coverage}].
nlohmann::json TextureScoresToJson(const std::vector<ViewTextureScore>& scores);

}  // namespace handrig
