#include "handrig/eval/texture_metrics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "cast_region.h"
#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/eval/image_metrics.h"
#include "handrig/eval/stats.h"

namespace handrig {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using eval_internal::CastRegion;

nlohmann::json Aggregate(const std::vector<const ViewTextureScore*>& scores) {
  std::vector<double> psnr;
  double ssim = 0, coverage = 0;
  for (const ViewTextureScore* s : scores) {
    psnr.push_back(s->psnr_db);
    ssim += s->ssim;
    coverage += s->coverage;
  }
  const double n = std::max<size_t>(1, scores.size());
  return {{"views", scores.size()},
          {"psnr_db_median", psnr.empty() ? kNaN : Percentile(psnr, 0.5)},
          {"psnr_db_min", psnr.empty() ? 0.0 : *std::min_element(psnr.begin(), psnr.end())},
          {"ssim_mean", ssim / n},
          {"coverage_mean", coverage / n}};
}

}  // namespace

cv::Mat RenderTexturedMesh(const TexturedMesh& mesh, const RayCaster& caster, const Camera& camera,
                           const Rigid3d& cam_from_world, const cv::Mat& region, cv::Mat* covered) {
  HR_CHECK(mesh.corner_uvs.size() == 3 * mesh.faces.size(), "3 UVs per face");
  HR_CHECK(mesh.atlas.type() == CV_8UC3, "the atlas is CV_8UC3");
  cv::Mat image(camera.height, camera.width, CV_8UC3, cv::Scalar::all(0));
  *covered = cv::Mat(image.size(), CV_8UC1, cv::Scalar(0));
  const float w = static_cast<float>(mesh.atlas.cols), h = static_cast<float>(mesh.atlas.rows);
  CastRegion(caster, camera, cam_from_world, region, [&](int x, int y, const RayHit& hit) {
    if (!hit.hit()) return;
    const size_t f = hit.triangle;
    const Eigen::Vector2f& b = hit.barycentric;
    const Eigen::Vector2f uv = (1 - b.x() - b.y()) * mesh.corner_uvs[3 * f] +
                               b.x() * mesh.corner_uvs[3 * f + 1] +
                               b.y() * mesh.corner_uvs[3 * f + 2];
    cv::Mat px;
    cv::getRectSubPix(mesh.atlas, {1, 1}, {uv.x() * w - 0.5f, uv.y() * h - 0.5f}, px);
    image.at<cv::Vec3b>(y, x) = px.at<cv::Vec3b>(0, 0);
    covered->at<uint8_t>(y, x) = 255;
  });
  return image;
}

cv::Mat RenderCoverage(const RayCaster& caster, const Camera& camera,
                       const Rigid3d& cam_from_world) {
  cv::Mat mask(camera.height, camera.width, CV_8UC1, cv::Scalar(0));
  CastRegion(caster, camera, cam_from_world, {}, [&](int x, int y, const RayHit& hit) {
    if (hit.hit()) mask.at<uint8_t>(y, x) = 255;
  });
  return mask;
}

std::vector<Eigen::Vector2f> ReadCornerUvsFile(const std::filesystem::path& path) {
  const std::string bytes = ReadFile(path);
  const std::string hint = "re-run the texture stage";
  if (bytes.size() < 16 || std::memcmp(bytes.data(), "HRUV", 4) != 0)
    throw Error("not a handrig UV file: " + path.string(), "no HRUV header", hint);
  uint32_t version = 0;
  uint64_t faces = 0;
  std::memcpy(&version, bytes.data() + 4, 4);
  std::memcpy(&faces, bytes.data() + 8, 8);
  if (version != 1 || bytes.size() != 16 + faces * 24)
    throw Error("malformed UV file: " + path.string(),
                fmt::format("version {}, {} bytes for {} faces", version, bytes.size(), faces),
                hint);
  std::vector<Eigen::Vector2f> uvs(faces * 3);
  for (size_t i = 0; i < uvs.size(); ++i) {
    float uv[2];
    std::memcpy(uv, bytes.data() + 16 + 8 * i, 8);
    uvs[i] = {uv[0], uv[1]};
  }
  return uvs;
}

ViewTextureScore ScoreView(const cv::Mat& photo, const cv::Mat& rendered, const cv::Mat& covered,
                           const cv::Mat& hand) {
  ViewTextureScore s;
  // A pixel at the silhouette mixes hand and background in an anti-aliased photo; one ray per
  // pixel cannot reproduce it whatever the texture, so only pixels whose 3x3 neighbourhood is
  // hand are scored.
  cv::Mat interior;
  cv::erode(hand, interior, cv::Mat::ones(3, 3, CV_8UC1));
  const cv::Mat evaluated = covered & interior;
  s.hand_pixels = cv::countNonZero(interior);
  s.coverage = s.hand_pixels ? double(cv::countNonZero(evaluated)) / s.hand_pixels : 0;
  cv::Mat composed = photo.clone();
  rendered.copyTo(composed, evaluated);
  s.psnr_db = MaskedPsnr(composed, photo, evaluated);
  s.ssim = MaskedSsim(composed, photo, evaluated);
  return s;
}

nlohmann::json TextureScoresToJson(const std::vector<ViewTextureScore>& scores) {
  std::vector<const ViewTextureScore*> used, held_out;
  nlohmann::json per_view = nlohmann::json::array();
  for (const ViewTextureScore& s : scores) {
    if (std::isfinite(s.psnr_db)) (s.held_out ? held_out : used).push_back(&s);
    per_view.push_back({{"name", s.name},
                        {"held_out", s.held_out},
                        {"psnr_db", s.psnr_db},
                        {"ssim", s.ssim},
                        {"coverage", s.coverage}});
  }
  const nlohmann::json a = Aggregate(used);
  nlohmann::json json = {{"views_evaluated", a["views"]},
                         {"psnr_db_median", a["psnr_db_median"]},
                         {"psnr_db_min", a["psnr_db_min"]},
                         {"ssim_mean", a["ssim_mean"]},
                         {"coverage_mean", a["coverage_mean"]}};
  if (!held_out.empty()) json["held_out"] = Aggregate(held_out);
  json["per_view"] = per_view;
  return json;
}

}  // namespace handrig
