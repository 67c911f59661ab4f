// BuildTexture: the steps of texture.h in order.
#include "handrig/texture/texture.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>

#include "handrig/core/error.h"
#include "internal.h"

namespace handrig {

namespace {

void CheckInputs(const TriangleMesh& mesh, const std::vector<TextureView>& views) {
  if (mesh.faces.empty())
    throw InputError("texture: the hand mesh has no faces", "mesh/hand.ply is empty",
                     "re-run the mesh stage");
  if (views.empty())
    throw InputError("texture: no photo to texture from",
                     "no view is left (all held out, or dense/images is empty)",
                     "check texture.holdout_every and the undistort stage");
  for (const TextureView& v : views) {
    HR_CHECK(v.image.type() == CV_8UC3 && v.image.cols == v.camera.width &&
                 v.image.rows == v.camera.height,
             "view " + v.name + ": image is not CV_8UC3 of the camera's size");
    HR_CHECK(v.mask.empty() || (v.mask.type() == CV_8UC1 && v.mask.size() == v.image.size()),
             "view " + v.name + ": mask is not CV_8UC1 of the image's size");
  }
}

}  // namespace

TextureResult BuildTexture(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                           const TextureOptions& options) {
  using namespace texture_internal;
  options.Check();
  CheckInputs(mesh, views);
  const auto start = std::chrono::steady_clock::now();
  const MeshAdjacency adjacency = BuildAdjacency(mesh);

  std::vector<std::vector<Eigen::Vector2f>> projections;
  Candidates candidates = CollectCandidates(mesh, views, options, &projections);
  long num_candidates = 0, num_back_facing = 0;
  for (const auto& face : candidates)
    for (const FaceCandidate& c : face) {
      ++num_candidates;
      num_back_facing += c.back_facing;
    }
  if (num_candidates == 0)
    throw Error("texture: no view sees any face of the mesh",
                fmt::format("{} views, {} faces: every face is outside the images, behind the "
                            "cameras, occluded or outside the hand masks",
                            views.size(), mesh.faces.size()),
                "the mesh and dense/sparse must be in the same frame: re-run the pipeline from "
                "the mesh stage");
  const int silhouette_drops = PreferInteriorViews(&candidates);
  const int outliers = RejectOutliers(options, &candidates);
  int changes = 0;
  const std::vector<int> labels =
      SelectViews(mesh, views, projections, candidates, adjacency, options, &changes);

  TextureResult result =
      BuildAtlas(mesh, views, labels, candidates, adjacency, projections, options);
  TextureSummary& s = result.summary;
  s.num_faces = static_cast<int>(mesh.faces.size());
  s.num_views = static_cast<int>(views.size());
  std::vector<bool> used(views.size(), false);
  for (int l : labels)
    if (l >= 0) used[l] = true;
  s.num_views_used = static_cast<int>(std::count(used.begin(), used.end(), true));
  s.num_outlier_rejections = outliers;
  s.num_silhouette_drops = silhouette_drops;
  s.num_label_changes = changes;
  s.mean_candidates = double(num_candidates) / mesh.faces.size();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (num_back_facing > num_candidates / 2)
    s.warnings.push_back(fmt::format(
        "the cameras see the back of {:.0f} % of the faces they see: the mesh is oriented inward "
        "(faces clockwise seen from outside)",
        100.0 * num_back_facing / num_candidates));
  if (s.num_unseen_faces > s.num_faces / 4)
    s.warnings.push_back(
        fmt::format("{} of {} faces are seen by no photo and coloured by diffusion",
                    s.num_unseen_faces, s.num_faces));
  if (s.texel_scale < options.texels_per_pixel)
    s.warnings.push_back(fmt::format("charts scaled to {:.2f} texels per pixel to fit {}^2",
                                     s.texel_scale, options.atlas_size));
  for (const std::string& w : s.warnings) spdlog::warn("texture: {}", w);
  spdlog::info(
      "texture: {} faces, {} charts from {} of {} views, {} unseen, atlas {}^2 ({:.0f} % used), "
      "seam RMS {:.1f} -> {:.1f}, {:.1f} s",
      s.num_faces, s.num_charts, s.num_views_used, s.num_views, s.num_unseen_faces, s.atlas_size,
      100 * s.atlas_fill, s.seam_rms_before, s.seam_rms_after, s.seconds);
  return result;
}

}  // namespace handrig
