#pragma once
// File I/O around RunMvs (mvs/mvs.h), for the stage wrapper: reading a COLMAP dense workspace and
// writing the stereo folder in COLMAP's layout.
#include <filesystem>

#include "handrig/mvs/mvs.h"

namespace handrig {

// Reads dense_dir/sparse (COLMAP model with PINHOLE cameras, as written by image_undistorter) and
// every registered image dense_dir/images/<name> as grey CV_32FC1 in [0, 1]: all of them now
// (kEager, DenseView::grey), or on demand (kOnDemand, DenseView::load_grey: RunMvs then keeps at
// most mvs.max_cached_views in memory). A missing or unreadable image is logged as a warning and
// left empty (RunMvs skips it). Throws Error when the model cannot be read or has a camera that is
// not PINHOLE / SIMPLE_PINHOLE.
// The grey images are ToGreyFloat's with options' highlight suppression.
enum class ImageLoading { kEager, kOnDemand };
DenseScene LoadDenseScene(const std::filesystem::path& dense_dir,
                          ImageLoading loading = ImageLoading::kEager,
                          const MvsOptions& options = {});

// BGR CV_8UC3 -> grey CV_32FC1 in [0, 1], less the highlights (SpecularLayer) unless
// options.highlight_margin_levels is 0.
cv::Mat ToGreyFloat(const cv::Mat& bgr, const MvsOptions& options = {});

// The estimated specular layer of a BGR CV_8UC3 image (MvsOptions::highlight_*), CV_32FC1 in
// 8-bit levels: per pixel s = max(0, m - opening(m) - margin) with m = min(B, G, R), the grey
// opening by a disc of radius_px, on the pixels whose (max - min) / max reaches min_chroma, else 0.
// The dichromatic model: a white light's specular reflection adds the same to every channel, so
// it lifts min(B, G, R), which on skin is low and varies slowly. Grey texture (newspaper, paper)
// is left alone; skin texture fainter than the margin too. Skin within radius_px of a feature
// darker than it by more than the margin keeps only the margin's contrast to it (the opening is a
// local minimum); a median instead of the opening kept that texture but removed little of the
// highlights (spread25 fused > 2 mm 1.51 %, seed 5 10.3 %).
cv::Mat SpecularLayer(const cv::Mat& bgr, double margin_levels, int radius_px, double min_chroma);

// stereo_dir/depth_maps/<name>.<kind>.bin and stereo_dir/normal_maps/<name>.<kind>.bin (folders
// created as needed), COLMAP's format (io/depth_map.h).
void WriteViewMaps(const std::filesystem::path& stereo_dir, const MvsViewResult& result);

// Reads back what WriteViewMaps wrote for the named view (the depth only when normal is null);
// false (with a warning) when a file is missing or unreadable. For RunMvs's map loader.
bool ReadViewMaps(const std::filesystem::path& stereo_dir, const std::string& name, MapKind kind,
                  FloatMap* depth, FloatMap* normal);

// stereo_dir/patch-match.cfg (per view: its name, then its source names comma-separated, or
// "__auto__, 20" when it has none) and stereo_dir/fusion.cfg (the names of the views that have
// maps, one per line), as COLMAP writes them.
void WriteStereoConfigs(const std::filesystem::path& stereo_dir, const MvsSummary& summary);

}  // namespace handrig
