// The mvs stage: handrig's PatchMatch stereo on the undistorted workspace (mvs/mvs.h).
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/keypoints/hand_detector.h"
#include "handrig/mvs/dense_io.h"
#include "handrig/mvs/mvs.h"
#include "pipeline/stages.h"

namespace handrig {

namespace {

// The forearm stub kept in the hand's box, as a share of the wrist -> middle MCP distance: the mesh
// keeps the wrist up to segment.wrist_grow_mm (45 mm) beyond the wrist joint, about half a palm.
constexpr double kForearmShareOfPalm = 0.5;

// Per view, the box of its most confident hand (keypoints/2d.json, HandAndWristBox); views
// without a hand keep no box (RunMvs falls back to the sparse points). A hand found only by
// tracking from the other photos does not set the box: its landmarks are less sure, and on
// curl50 their boxes halved the ROI of the views behind the wrist and cut the curled fingers
// (mesh mean 2.25 -> 2.60 mm).
int SetHandBoxes(const std::vector<ImageHands>& detections, DenseScene* scene) {
  std::map<std::string, const ImageHands*> by_name;
  for (const ImageHands& image : detections) by_name[image.name] = &image;
  int boxes = 0;
  for (DenseView& view : scene->views) {
    const auto it = by_name.find(view.name);
    if (it == by_name.end() || it->second->hands.empty() || it->second->hands.front().tracked)
      continue;
    view.roi = HandAndWristBox(it->second->hands.front(), kForearmShareOfPalm);
    ++boxes;
  }
  return boxes;
}

}  // namespace

StageResult RunMvsStage(StageContext& ctx) {
  const MvsOptions& options = ctx.config->mvs;
  DenseScene scene = LoadDenseScene(ctx.In("dense"), ImageLoading::kOnDemand, options);
  int hand_boxes = 0;
  if (options.roi == MvsRoi::kHand)
    hand_boxes = SetHandBoxes(ImageHandsFromJson(ReadJson(ctx.In("keypoints/2d.json"))), &scene);
  const auto stereo = ctx.Out("dense/stereo/patch-match.cfg").parent_path();
  // The geometric passes' unfiltered maps are not outputs: they stay in the stage's temp folder.
  const auto passes = ctx.tmp / "geometric_passes";
  const auto dir_of = [&](MapKind kind) {
    return kind == MapKind::kGeometricUnfiltered ? passes : stereo;
  };
  const auto on_view = [&](const MvsViewResult& view) {
    WriteViewMaps(dir_of(view.kind), view);
    spdlog::debug("mvs: {} {}: {} valid pixels, sources {}", MapKindName(view.kind), view.name,
                  view.num_valid, fmt::format("{}", fmt::join(view.source_names, ",")));
  };
  // The geometric passes read the maps back from the files just written, so that memory stays
  // bounded by mvs.max_cached_views views.
  const auto reload = [&](const std::string& name, MapKind kind, FloatMap* depth,
                          FloatMap* normal) {
    return ReadViewMaps(dir_of(kind), name, kind, depth, normal);
  };
  const MvsSummary summary = RunMvs(scene, options, on_view, reload);
  const MapKind final_kind = options.geom_consistency ? MapKind::kGeometric : MapKind::kPhotometric;
  const FreeSpaceSummary free_space =
      FilterFreeSpaceViolations(scene, options, final_kind, reload, on_view);
  WriteStereoConfigs(stereo, summary);

  long valid = 0, roi_pixels = 0, hypotheses = 0;
  int with_depth = 0;
  double coarse = 0, fine = 0, photometric_filter = 0, geometric = 0, geometric_filter = 0;
  for (const MvsViewStats& v : summary.views) {
    const int n = options.geom_consistency ? v.valid_geometric : v.valid_photometric;
    valid += n;
    roi_pixels += v.roi_pixels;
    with_depth += n > 0;
    coarse += v.seconds_coarse, fine += v.seconds_fine;
    photometric_filter += v.seconds_photometric_filter;
    geometric += v.seconds_geometric, geometric_filter += v.seconds_geometric_filter;
    hypotheses += v.hypotheses_scored;
  }
  if (with_depth == 0)
    throw Error("mvs found no depth in any view", "no pixel was consistent across source views",
                "check that the photos overlap and are sharp; mvs.roi=full and more "
                "mvs.num_source_views can help");

  StageResult result;
  const double per_view =
      (summary.seconds + free_space.seconds) / std::max<size_t>(1, summary.views.size());
  result.summary = {{"views", summary.views.size()},
                    {"views_with_depth", with_depth},
                    {"valid_pixels", valid - free_space.pixels_zeroed},
                    {"free_space_zeroed_pixels", free_space.pixels_zeroed},
                    {"free_space_seconds", free_space.seconds},
                    {"roi_pixels", roi_pixels},
                    {"views_with_hand_box", hand_boxes},
                    {"fusion_input_type", summary.fusion_input_type},
                    {"seconds_per_view", per_view},
                    {"image_loads", summary.image_loads},
                    {"hypotheses_scored", hypotheses},
                    {"seconds_by_step",
                     {{"coarse", coarse},
                      {"fine", fine},
                      {"photometric_filter", photometric_filter},
                      {"geometric", geometric},
                      {"geometric_filter", geometric_filter},
                      {"free_space_filter", free_space.seconds}}},
                    {"warnings", summary.warnings}};
  result.line = fmt::format(
      "{} of {} views with depth, {:.1f} M valid pixels ({:.2f} M behind surfaces that other "
      "views saw dropped, {:.1f} s), {:.1f} s per view",
      with_depth, summary.views.size(), (valid - free_space.pixels_zeroed) / 1e6,
      free_space.pixels_zeroed / 1e6, free_space.seconds, per_view);
  return result;
}

}  // namespace handrig
