#pragma once
// File I/O around RunMvs (mvs/mvs.h), for the stage wrapper: reading a COLMAP dense workspace and
// writing the stereo folder in COLMAP's layout.
#include <filesystem>

#include "handrig/mvs/mvs.h"

namespace handrig {

// Reads dense_dir/sparse (COLMAP model with PINHOLE cameras, as written by image_undistorter) and
// every registered image dense_dir/images/<name> as grey CV_32FC1 in [0, 1]. A missing or
// unreadable image is logged as a warning and left empty (RunMvs skips it). Throws Error when the
// model cannot be read or has a camera that is not PINHOLE / SIMPLE_PINHOLE.
DenseScene LoadDenseScene(const std::filesystem::path& dense_dir);

// BGR CV_8UC3 -> grey CV_32FC1 in [0, 1].
cv::Mat ToGreyFloat(const cv::Mat& bgr);

// stereo_dir/depth_maps/<name>.<kind>.bin and stereo_dir/normal_maps/<name>.<kind>.bin (folders
// created as needed), COLMAP's format (io/depth_map.h).
void WriteViewMaps(const std::filesystem::path& stereo_dir, const MvsViewResult& result);

// stereo_dir/patch-match.cfg (per view: its name, then its source names comma-separated, or
// "__auto__, 20" when it has none) and stereo_dir/fusion.cfg (the names of the views that have
// maps, one per line), as COLMAP writes them.
void WriteStereoConfigs(const std::filesystem::path& stereo_dir, const MvsSummary& summary);

}  // namespace handrig
