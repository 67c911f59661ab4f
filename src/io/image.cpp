#include "handrig/io/image.h"

#include <libheif/heif.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "handrig/core/error.h"
#include "handrig/core/files.h"

namespace handrig {

namespace {

constexpr std::array<const char*, 7> kImageExtensions = {".jpg",  ".jpeg", ".png", ".tif",
                                                         ".tiff", ".heic", ".heif"};

std::string LowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool IsJpegExtension(const std::filesystem::path& path) {
  const std::string ext = LowerExtension(path);
  return ext == ".jpg" || ext == ".jpeg";
}

[[noreturn]] void ThrowUnreadable(const std::filesystem::path& path, const std::string& why) {
  throw Error("cannot read image " + path.string(), why,
              "re-copy the photo from the phone, or remove it from the folder");
}

// ---- HEIF via libheif ----

struct HeifDeleter {
  void operator()(heif_context* p) const { heif_context_free(p); }
  void operator()(heif_image_handle* p) const { heif_image_handle_release(p); }
  void operator()(heif_image* p) const { heif_image_release(p); }
};
template <class T>
using HeifPtr = std::unique_ptr<T, HeifDeleter>;

void CheckHeif(heif_error err, const std::filesystem::path& path) {
  if (err.code != heif_error_Ok) ThrowUnreadable(path, std::string("libheif: ") + err.message);
}

// Copies an interleaved RGB plane (8 bit, or 16 bit little-endian holding `bits` bits) to BGR.
cv::Mat InterleavedRgbToBgr(const uint8_t* data, int stride, int width, int height, int bits) {
  cv::Mat rgb;
  if (bits <= 8) {
    rgb = cv::Mat(height, width, CV_8UC3, const_cast<uint8_t*>(data), stride).clone();
  } else {
    cv::Mat wide(height, width, CV_16UC3, const_cast<uint8_t*>(data), stride);
    wide.convertTo(rgb, CV_8UC3, 255.0 / ((1 << bits) - 1));
  }
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

// Decodes the primary image; libheif applies the HEIF transformations (display orientation).
cv::Mat ReadHeif(const std::filesystem::path& path) {
  HeifPtr<heif_context> ctx(heif_context_alloc());
  CheckHeif(heif_context_read_from_file(ctx.get(), path.c_str(), nullptr), path);
  heif_image_handle* raw_handle = nullptr;
  CheckHeif(heif_context_get_primary_image_handle(ctx.get(), &raw_handle), path);
  HeifPtr<heif_image_handle> handle(raw_handle);
  const int luma_bits = heif_image_handle_get_luma_bits_per_pixel(handle.get());
  const heif_chroma chroma =
      luma_bits > 8 ? heif_chroma_interleaved_RRGGBB_LE : heif_chroma_interleaved_RGB;
  heif_image* raw_image = nullptr;
  CheckHeif(heif_decode_image(handle.get(), &raw_image, heif_colorspace_RGB, chroma, nullptr),
            path);
  HeifPtr<heif_image> image(raw_image);
  int stride = 0;
  const uint8_t* data =
      heif_image_get_plane_readonly(image.get(), heif_channel_interleaved, &stride);
  if (!data) ThrowUnreadable(path, "libheif returned no interleaved RGB plane");
  const int width = heif_image_get_width(image.get(), heif_channel_interleaved);
  const int height = heif_image_get_height(image.get(), heif_channel_interleaved);
  const int bits = heif_image_get_bits_per_pixel_range(image.get(), heif_channel_interleaved);
  return InterleavedRgbToBgr(data, stride, width, height, bits);
}

// ---- JPEG structure ----

using Bytes = const unsigned char*;

// Index just past the entropy-coded data that starts at `i`, i.e. of the 0xFF starting the next
// marker; npos when the data runs to the end of the file.
size_t SkipEntropyCodedData(Bytes p, size_t n, size_t i) {
  while (i < n) {
    const void* ff = std::memchr(p + i, 0xFF, n - i);
    if (!ff) return std::string::npos;
    const size_t j = static_cast<size_t>(static_cast<Bytes>(ff) - p);
    if (j + 1 >= n) return std::string::npos;
    const unsigned char b = p[j + 1];
    const bool stuffed_or_restart = b == 0x00 || (b >= 0xD0 && b <= 0xD7);
    if (!stuffed_or_restart) return j;
    i = j + 2;
  }
  return std::string::npos;
}

}  // namespace

bool IsImageExtension(const std::filesystem::path& path) {
  const std::string ext = LowerExtension(path);
  return std::find(kImageExtensions.begin(), kImageExtensions.end(), ext) != kImageExtensions.end();
}

std::string AcceptedImageExtensions() {
  std::string out;
  for (const char* ext : kImageExtensions) out += (out.empty() ? "" : ", ") + std::string(ext);
  return out;
}

bool ReadImageAppliesOrientation(const std::filesystem::path& path) {
  const std::string ext = LowerExtension(path);
  return ext == ".heic" || ext == ".heif";
}

bool IsCompleteJpeg(const std::string& jpeg) {
  const auto* p = reinterpret_cast<Bytes>(jpeg.data());
  const size_t n = jpeg.size();
  if (n < 4 || p[0] != 0xFF || p[1] != 0xD8) return false;
  size_t i = 2;
  while (i < n) {
    while (i < n && p[i] != 0xFF) ++i;  // stray bytes between segments (libjpeg skips them too)
    while (i < n && p[i] == 0xFF) ++i;  // fill bytes
    if (i >= n) return false;
    const unsigned char marker = p[i++];
    if (marker == 0xD9) return true;                                     // EOI
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // no length field
    if (i + 2 > n) return false;
    const size_t length = (size_t{p[i]} << 8) | p[i + 1];
    if (length < 2 || i + length > n) return false;
    i += length;
    if (marker == 0xDA) {  // SOS: the scan's entropy-coded data follows its header
      i = SkipEntropyCodedData(p, n, i);
      if (i == std::string::npos) return false;
    }
  }
  return false;
}

cv::Mat ReadImage(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) ThrowUnreadable(path, "the file does not exist");
  if (ReadImageAppliesOrientation(path)) return ReadHeif(path);
  const std::string bytes = ReadFile(path);
  if (IsJpegExtension(path) && !IsCompleteJpeg(bytes)) {
    ThrowUnreadable(path,
                    "the JPEG is truncated or damaged (its image data ends before the "
                    "end-of-image marker)");
  }
  const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  cv::Mat image;
  try {
    image = cv::imdecode(buffer, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    ThrowUnreadable(path, std::string("OpenCV: ") + e.what());
  }
  if (image.empty()) ThrowUnreadable(path, "OpenCV cannot decode it (damaged or not an image)");
  return image;
}

void WriteJpeg(const std::filesystem::path& path, const cv::Mat& bgr, int quality) {
  HR_CHECK(bgr.type() == CV_8UC3 && !bgr.empty(), "WriteJpeg needs a non-empty CV_8UC3 image");
  HR_CHECK(quality >= 1 && quality <= 100, "JPEG quality must be 1..100");
  std::vector<uchar> encoded;
  if (!cv::imencode(".jpg", bgr, encoded, {cv::IMWRITE_JPEG_QUALITY, quality})) {
    throw Error("cannot encode JPEG " + path.string(), "OpenCV's JPEG encoder failed");
  }
  WriteFileAtomic(path, std::string(encoded.begin(), encoded.end()));
}

cv::Mat ApplyExifOrientation(const cv::Mat& image, int orientation) {
  HR_CHECK(orientation >= 1 && orientation <= 8,
           "EXIF orientation must be 1..8, got " + std::to_string(orientation));
  cv::Mat out;
  switch (orientation) {
    case 1:
      out = image.clone();
      break;
    case 2:
      cv::flip(image, out, 1);
      break;
    case 3:
      cv::rotate(image, out, cv::ROTATE_180);
      break;
    case 4:
      cv::flip(image, out, 0);
      break;
    case 5:
      cv::transpose(image, out);
      break;
    case 6:
      cv::rotate(image, out, cv::ROTATE_90_CLOCKWISE);
      break;
    case 7: {
      cv::Mat transposed;
      cv::transpose(image, transposed);
      cv::rotate(transposed, out, cv::ROTATE_180);
      break;
    }
    case 8:
      cv::rotate(image, out, cv::ROTATE_90_COUNTERCLOCKWISE);
      break;
  }
  return out;
}

}  // namespace handrig
