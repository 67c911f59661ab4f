#include "handrig/io/depth_map.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <string>
#include <system_error>

#include "handrig/core/error.h"
#include "handrig/core/files.h"

namespace handrig {

static_assert(std::endian::native == std::endian::little, "COLMAP maps are little-endian");

namespace {

constexpr int kMaxDimension = 1 << 16;  // pixels; anything larger is a garbled header
constexpr int kMaxChannels = 64;
constexpr size_t kMaxHeaderLength = 64;

[[noreturn]] void ThrowBadMap(const std::filesystem::path& path, const std::string& why) {
  throw Error("cannot read COLMAP depth/normal map " + path.string(), why,
              "the file is damaged; re-run the stage that wrote it");
}

// Parses "width&height&channels&" at the start of `bytes`; returns the offset of the data.
size_t ParseHeader(const std::string& bytes, const std::filesystem::path& path, int dims[3]) {
  size_t pos = 0;
  for (int k = 0; k < 3; ++k) {
    const size_t amp = bytes.find('&', pos);
    if (amp == std::string::npos || amp > kMaxHeaderLength)
      ThrowBadMap(path, "the header 'width&height&channels&' is missing or malformed");
    const auto [end, ec] = std::from_chars(bytes.data() + pos, bytes.data() + amp, dims[k]);
    if (ec != std::errc() || end != bytes.data() + amp || pos == amp)
      ThrowBadMap(path, "the header 'width&height&channels&' is malformed");
    pos = amp + 1;
  }
  return pos;
}

void CheckDimensions(const int dims[3], const std::filesystem::path& path) {
  const bool ok = dims[0] > 0 && dims[0] <= kMaxDimension && dims[1] > 0 &&
                  dims[1] <= kMaxDimension && dims[2] > 0 && dims[2] <= kMaxChannels;
  if (!ok)
    ThrowBadMap(path, "absurd header " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) +
                          "x" + std::to_string(dims[2]));
}

}  // namespace

FloatMap FloatMap::Filled(int width, int height, int channels, float value) {
  HR_CHECK(width >= 0 && height >= 0 && channels >= 0);
  FloatMap map{width, height, channels, {}};
  map.data.assign(static_cast<size_t>(width) * height * channels, value);
  return map;
}

FloatMap ReadColmapMap(const std::filesystem::path& path) {
  // The header, then the values straight into the map (one buffer: a 23 MB normal map read
  // through a string first took twice the time, most of it faulting in fresh pages).
  std::streamoff size = 0;
  std::ifstream in = OpenBinary(path, &size);
  std::string header(static_cast<size_t>(std::clamp<std::streamoff>(size, 0, kMaxHeaderLength + 1)),
                     '\0');
  if (size < 0 || !in.read(header.data(), static_cast<std::streamsize>(header.size())))
    ThrowBadMap(path, "the file could not be read");
  int dims[3];
  const size_t offset = ParseHeader(header, path, dims);
  CheckDimensions(dims, path);
  FloatMap map{dims[0], dims[1], dims[2], {}};
  const size_t count = static_cast<size_t>(dims[0]) * dims[1] * dims[2];
  const size_t have = static_cast<size_t>(size) - offset;
  if (have != count * sizeof(float))
    ThrowBadMap(path, "the header promises " + std::to_string(count * sizeof(float)) +
                          " bytes of data but the file has " + std::to_string(have) +
                          (have < count * sizeof(float) ? " (truncated)" : ""));
  map.data.resize(count);
  in.seekg(static_cast<std::streamoff>(offset));
  if (!in.read(reinterpret_cast<char*>(map.data.data()), static_cast<std::streamsize>(have)))
    ThrowBadMap(path, "the file could not be read to its end");
  return map;
}

void WriteColmapMap(const std::filesystem::path& path, const FloatMap& map) {
  HR_CHECK(map.width > 0 && map.height > 0 && map.channels > 0, "empty FloatMap");
  HR_CHECK(map.data.size() == static_cast<size_t>(map.width) * map.height * map.channels,
           "FloatMap data size does not match its dimensions");
  const std::string header = std::to_string(map.width) + "&" + std::to_string(map.height) + "&" +
                             std::to_string(map.channels) + "&";
  WriteFileAtomic(path,
                  {header, std::string_view(reinterpret_cast<const char*>(map.data.data()),
                                            map.data.size() * sizeof(float))},
                  FileSync::kLater);
}

}  // namespace handrig
