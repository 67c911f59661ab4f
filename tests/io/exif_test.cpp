#include "handrig/io/exif.h"

#include <gtest/gtest.h>
#include <libheif/heif.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/io/image.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

class ExifTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("handrig_exif_test_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path WritePlainJpeg(const std::string& name) {
    cv::Mat image(30, 40, CV_8UC3, cv::Scalar(10, 120, 200));
    EXPECT_TRUE(cv::imwrite((dir_ / name).string(), image));
    return dir_ / name;
  }
  fs::path dir_;
};

ExifInfo PhoneLike() {
  ExifInfo info;
  info.make = "Apple";
  info.model = "iPhone 12";
  info.orientation = 6;
  info.focal_length_mm = 4.2;
  info.focal_length_35mm = 26;
  return info;
}

TEST_F(ExifTest, PlainJpegHasDefaults) {
  const ExifInfo info = ReadExif(WritePlainJpeg("plain.jpg"));
  EXPECT_EQ(info, ExifInfo{});
  EXPECT_EQ(info.orientation, 1);
}

TEST_F(ExifTest, WriteThenReadBack) {
  const fs::path path = WritePlainJpeg("phone.jpg");
  const cv::Mat before = ReadImage(path);
  WriteExif(path, PhoneLike());
  const ExifInfo info = ReadExif(path);
  EXPECT_EQ(info.make, "Apple");
  EXPECT_EQ(info.model, "iPhone 12");
  EXPECT_EQ(info.orientation, 6);
  ASSERT_TRUE(info.focal_length_mm.has_value());
  EXPECT_DOUBLE_EQ(*info.focal_length_mm, 4.2);
  ASSERT_TRUE(info.focal_length_35mm.has_value());
  EXPECT_DOUBLE_EQ(*info.focal_length_35mm, 26);
  EXPECT_FALSE(info.focal_plane_x_resolution.has_value());
  // Pixels are untouched and still stored unrotated (we apply the orientation, not the decoder).
  const cv::Mat after = ReadImage(path);
  EXPECT_EQ(after.size(), cv::Size(40, 30));
  EXPECT_EQ(cv::norm(before, after, cv::NORM_INF), 0);
}

TEST_F(ExifTest, FocalPlaneAndPixelDimensionsRoundTrip) {
  const fs::path path = WritePlainJpeg("camera.jpg");
  ExifInfo in;
  in.make = "Canon";
  in.model = "Canon EOS 6D";
  in.focal_length_mm = 35;
  in.focal_plane_x_resolution = 5472.0 / 35.8;
  in.focal_plane_resolution_unit = 4;
  in.pixel_x_dimension = 5472;
  in.pixel_y_dimension = 3648;
  WriteExif(path, in);
  const ExifInfo out = ReadExif(path);
  EXPECT_EQ(out.make, in.make);
  EXPECT_EQ(out.model, in.model);
  EXPECT_EQ(out.orientation, 1);
  EXPECT_FALSE(out.focal_length_35mm.has_value());
  ASSERT_TRUE(out.focal_plane_x_resolution.has_value());
  EXPECT_NEAR(*out.focal_plane_x_resolution, 152.849, 1e-3);  // stored to 1/1000
  EXPECT_EQ(out.focal_plane_resolution_unit, 4);
  EXPECT_EQ(out.pixel_x_dimension, 5472);
  EXPECT_EQ(out.pixel_y_dimension, 3648);
}

TEST_F(ExifTest, RewritingReplacesTags) {
  const fs::path path = WritePlainJpeg("twice.jpg");
  WriteExif(path, PhoneLike());
  ExifInfo second = PhoneLike();
  second.orientation = 3;
  second.model = "iPhone 13";
  WriteExif(path, second);
  const ExifInfo info = ReadExif(path);
  EXPECT_EQ(info.orientation, 3);
  EXPECT_EQ(info.model, "iPhone 13");
}

TEST_F(ExifTest, MissingFileIsAnErrorAndGarbageGivesDefaults) {
  EXPECT_THROW(ReadExif(dir_ / "missing.jpg"), Error);
  WriteFileAtomic(dir_ / "junk.jpg", "not a jpeg at all");
  EXPECT_EQ(ReadExif(dir_ / "junk.jpg"), ExifInfo{});
  EXPECT_THROW(WriteExif(dir_ / "missing.jpg", PhoneLike()), Error);
}

TEST_F(ExifTest, PngWithoutExifHasDefaults) {
  cv::Mat image(10, 10, CV_8UC3, cv::Scalar::all(5));
  ASSERT_TRUE(cv::imwrite((dir_ / "p.png").string(), image));
  EXPECT_EQ(ReadExif(dir_ / "p.png"), ExifInfo{});
}

// The TIFF-structured EXIF (after "Exif\0\0") of a JPEG written by WriteExif.
std::string ExifTiffOf(const fs::path& jpeg) {
  const std::string bytes = ReadFile(jpeg);
  const size_t at = bytes.find(std::string("Exif\0\0", 6));
  if (at == std::string::npos || at < 4) return {};
  const size_t length = (size_t{static_cast<unsigned char>(bytes[at - 2])} << 8) |
                        static_cast<unsigned char>(bytes[at - 1]);
  return bytes.substr(at + 6, length - 2 - 6);
}

TEST_F(ExifTest, ReadsExifFromHeic) {
  if (!heif_have_encoder_for_format(heif_compression_HEVC)) {
    GTEST_SKIP() << "this libheif has no HEVC encoder, so no HEIC test file can be made";
  }
  const fs::path donor = WritePlainJpeg("donor.jpg");
  WriteExif(donor, PhoneLike());
  const std::string tiff = ExifTiffOf(donor);
  ASSERT_FALSE(tiff.empty());

  heif_image* image = nullptr;
  ASSERT_EQ(
      heif_image_create(64, 48, heif_colorspace_RGB, heif_chroma_interleaved_RGB, &image).code,
      heif_error_Ok);
  heif_image_add_plane(image, heif_channel_interleaved, 64, 48, 8);
  int stride = 0;
  uint8_t* plane = heif_image_get_plane(image, heif_channel_interleaved, &stride);
  for (int r = 0; r < 48; ++r) std::fill(plane + r * stride, plane + r * stride + 64 * 3, 128);
  heif_context* ctx = heif_context_alloc();
  heif_encoder* encoder = nullptr;
  heif_context_get_encoder_for_format(ctx, heif_compression_HEVC, &encoder);
  heif_image_handle* handle = nullptr;
  ASSERT_EQ(heif_context_encode_image(ctx, image, encoder, nullptr, &handle).code, heif_error_Ok);
  ASSERT_EQ(
      heif_context_add_exif_metadata(ctx, handle, tiff.data(), static_cast<int>(tiff.size())).code,
      heif_error_Ok);
  const fs::path heic = dir_ / "IMG_0001.HEIC";
  ASSERT_EQ(heif_context_write_to_file(ctx, heic.c_str()).code, heif_error_Ok);
  heif_image_handle_release(handle);
  heif_encoder_release(encoder);
  heif_context_free(ctx);
  heif_image_release(image);

  const ExifInfo info = ReadExif(heic);
  EXPECT_EQ(info.make, "Apple");
  EXPECT_EQ(info.model, "iPhone 12");
  EXPECT_EQ(info.orientation, 6);
  EXPECT_EQ(info.focal_length_35mm, 26);
}

}  // namespace
}  // namespace handrig
