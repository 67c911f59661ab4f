#pragma once
// COLMAP's depth and normal maps (dense/stereo/{depth_maps,normal_maps}/*.bin).
//
// File format: the ASCII header "width&height&channels&" followed by width*height*channels
// float32 little-endian values in planar order: element (row, col, ch) is value number
// ch*width*height + row*width + col. Depth maps have 1 channel, in model units along the camera's
// z axis; a depth <= 0 means "no depth". Normal maps have 3 channels (x, y, z of a unit normal in
// the camera frame: x right, y down, z forward).
#include <filesystem>
#include <vector>

#include "handrig/core/error.h"

namespace handrig {

struct FloatMap {
  int width = 0, height = 0, channels = 0;
  std::vector<float> data;  // width*height*channels values, COLMAP's planar order (see above)

  // A width x height x channels map with every value set to `value`.
  static FloatMap Filled(int width, int height, int channels, float value = 0);

  size_t Index(int row, int col, int ch = 0) const {
    return (static_cast<size_t>(ch) * height + row) * width + col;
  }
  bool Contains(int row, int col, int ch = 0) const {
    return row >= 0 && row < height && col >= 0 && col < width && ch >= 0 && ch < channels;
  }
  // HR_CHECK the bounds; inline, as the stereo's inner loops call them.
  float& at(int row, int col, int ch = 0) {
    HR_CHECK(Contains(row, col, ch), "FloatMap index out of range");
    return data[Index(row, col, ch)];
  }
  float at(int row, int col, int ch = 0) const {
    HR_CHECK(Contains(row, col, ch), "FloatMap index out of range");
    return data[Index(row, col, ch)];
  }
};

// Throws Error naming the file when it is missing, its header is malformed or absurd, or its
// size does not match the header (truncated or trailing bytes).
FloatMap ReadColmapMap(const std::filesystem::path& path);

// Writes atomically (temp file + rename), without an fsync: in the pipeline the maps are a stage's
// outputs, which the driver syncs once before it moves them in (core/files.h, FileSync::kLater);
// synth's GT depth maps are not synced, like its photos (a capture can be rendered again).
// HR_CHECKs that data.size() matches the dimensions.
void WriteColmapMap(const std::filesystem::path& path, const FloatMap& map);

}  // namespace handrig
