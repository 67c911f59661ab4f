#pragma once
// Reading and writing photos.
//
// Pixels are cv::Mat CV_8UC3 in BGR order (OpenCV's convention), row-major, (row, col) = (y, x)
// with the origin at the top-left pixel.
//
// Orientation: JPEG/PNG/TIFF are returned as *stored* (EXIF orientation is ignored when decoding);
// the caller applies ApplyExifOrientation with the orientation from ReadExif. HEIF/HEIC is
// different: libheif applies the HEIF transformation properties (irot/imir/clap) while decoding,
// which are the normative orientation of a HEIF file, so ReadImage returns it already in display
// orientation and its EXIF orientation must NOT be applied again
// (ReadImageAppliesOrientation(path) tells which case a path is).
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

namespace handrig {

// True for .jpg .jpeg .png .tif .tiff .heic .heif, in any letter case.
bool IsImageExtension(const std::filesystem::path& path);

// The accepted extensions for messages: ".jpg, .jpeg, .png, .tif, .tiff, .heic, .heif".
std::string AcceptedImageExtensions();

// True for HEIF/HEIC paths (by extension), whose ReadImage result is already display-oriented.
bool ReadImageAppliesOrientation(const std::filesystem::path& path);

// Decodes a photo to CV_8UC3 BGR (grey images are expanded, 16-bit is reduced to 8-bit).
// Throws handrig::Error naming the file when it is missing, not decodable, or a truncated JPEG
// (the entropy-coded data of the first image ends before its EOI marker: OpenCV would silently
// fill the rest with grey). Corrupted bytes *inside* a complete JPEG are not detected.
cv::Mat ReadImage(const std::filesystem::path& path);

// True when `jpeg` is a complete JPEG stream: SOI, marker segments, and every scan's
// entropy-coded data followed by markers up to an EOI. Data after the EOI (Samsung trailers,
// MPF secondary images) is allowed.
bool IsCompleteJpeg(const std::string& jpeg);

// Encodes `bgr` (CV_8UC3) as baseline JPEG, quality 1..100, without EXIF, and writes it
// atomically (temp file + rename). Throws Error when the file cannot be written.
void WriteJpeg(const std::filesystem::path& path, const cv::Mat& bgr, int quality);

// Returns `image` (stored orientation) rotated/flipped to display orientation for an EXIF
// Orientation value 1..8 (TIFF/EXIF spec, tag 0x0112):
//   1 as is            2 mirror left-right      3 rotate 180°          4 mirror top-bottom
//   5 transpose        6 rotate 90° clockwise   7 transverse           8 rotate 90°
//   counter-clockwise
// (transpose: stored (r, c) -> (c, r); transverse: stored (r, c) -> (C-1-c, R-1-r) for an R×C
// image). 5..8 swap width and height. Other values are a programmer error (ReadExif only returns
// 1..8).
cv::Mat ApplyExifOrientation(const cv::Mat& image, int orientation);

}  // namespace handrig
