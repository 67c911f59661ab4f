// The texture stage: the skin atlas of the hand mesh from the undistorted photos and hand masks.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/core/threads.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/image.h"
#include "handrig/io/ply.h"
#include "handrig/texture/texture.h"
#include "pipeline/stages.h"

namespace handrig {

namespace {

// The registered images of the dense workspace sorted by name (the order holdout_every counts).
std::vector<const Image*> ImagesByName(const SparseModel& model) {
  std::vector<const Image*> images;
  for (const auto& [id, image] : model.images) images.push_back(&image);
  std::sort(images.begin(), images.end(),
            [](const Image* a, const Image* b) { return a->name < b->name; });
  return images;
}

cv::Mat ReadMask(const StageContext& ctx, const std::string& image_name, const cv::Size& size) {
  const auto path = ctx.In("segment/masks") / std::filesystem::path(image_name).replace_extension(".png");
  if (!std::filesystem::exists(path)) return {};
  cv::Mat mask = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (mask.empty())
    throw Error("texture: cannot read the hand mask " + path.string(), "not a PNG image",
                "re-run the segment stage: handrig run-pipeline -w WS --from segment");
  if (mask.size() != size) cv::resize(mask, mask, size, 0, 0, cv::INTER_NEAREST);
  return mask;
}

TextureView LoadView(const StageContext& ctx, const SparseModel& model, const Image& image) {
  TextureView view;
  view.name = image.name;
  view.camera = model.cameras.at(image.camera_id);
  view.cam_from_world = {image.cam_from_world_rotation, image.cam_from_world_translation};
  view.image = ReadImage(ctx.In("dense/images") / image.name);
  if (view.image.cols != view.camera.width || view.image.rows != view.camera.height)
    throw Error("texture: dense/images/" + image.name + " does not match its camera",
                fmt::format("image {}x{}, camera {}x{}", view.image.cols, view.image.rows,
                            view.camera.width, view.camera.height),
                "re-run the undistort stage: handrig run-pipeline -w WS --from undistort");
  view.mask = ReadMask(ctx, image.name, view.image.size());
  return view;
}

nlohmann::json SummaryJson(const TextureSummary& s) {
  return {{"faces", s.num_faces},
          {"views", s.num_views},
          {"views_used", s.num_views_used},
          {"charts", s.num_charts},
          {"unseen_faces", s.num_unseen_faces},
          {"unseen_charts", s.num_unseen_charts},
          {"outlier_rejections", s.num_outlier_rejections},
          {"silhouette_drops", s.num_silhouette_drops},
          {"label_changes", s.num_label_changes},
          {"mean_candidates", s.mean_candidates},
          {"atlas_size", s.atlas_size},
          {"texel_scale", s.texel_scale},
          {"atlas_fill", s.atlas_fill},
          {"seam_rms_before", s.seam_rms_before},
          {"seam_rms_after", s.seam_rms_after},
          {"seconds", s.seconds},
          {"warnings", s.warnings}};
}

}  // namespace

StageResult RunTextureStage(StageContext& ctx) {
  const TextureOptions& options = ctx.config->texture;
  const TriangleMesh mesh = ReadPlyMesh(ctx.In("mesh/hand.ply"));
  const SparseModel model = ReadSparseModel(ctx.In("dense/sparse"));
  const std::vector<const Image*> images = ImagesByName(model);
  std::vector<const Image*> used;
  std::vector<std::string> held_out;
  for (size_t i = 0; i < images.size(); ++i) {
    if (IsHeldOutView(static_cast<int>(i), options.holdout_every))
      held_out.push_back(images[i]->name);
    else
      used.push_back(images[i]);
  }
  std::vector<TextureView> views(used.size());
  ParallelFor(0, static_cast<int>(used.size()),
              [&](int i) { views[i] = LoadView(ctx, model, *used[i]); });
  int without_mask = 0;
  for (const TextureView& v : views) without_mask += v.mask.empty();

  TextureResult r = BuildTexture(mesh, views, options);
  if (without_mask > 0)
    r.summary.warnings.push_back(fmt::format("{} views have no hand mask", without_mask));
  std::vector<uchar> png;
  if (!cv::imencode(".png", r.atlas, png))
    throw Error("texture: the atlas could not be encoded as PNG");
  WriteFileAtomic(ctx.Out("texture/atlas.png"), std::string(png.begin(), png.end()));
  WriteFileAtomic(ctx.Out("texture/uv.bin"), SerializeCornerUvs(r.corner_uvs));
  nlohmann::json summary = SummaryJson(r.summary);
  summary["held_out_images"] = held_out;
  WriteJson(ctx.Out("texture/texture.json"), summary);

  StageResult result;
  result.summary = summary;
  result.line = fmt::format(
      "atlas {}^2: {} charts from {} views, {} of {} faces by diffusion, {} held out",
      r.summary.atlas_size, r.summary.num_charts, r.summary.num_views_used,
      r.summary.num_unseen_faces, r.summary.num_faces, held_out.size());
  return result;
}

}  // namespace handrig
