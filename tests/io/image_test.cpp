#include "handrig/io/image.h"

#include <gtest/gtest.h>
#include <libheif/heif.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

class ImageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("handrig_image_test_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

cv::Mat Noise(int rows, int cols, int seed) {
  cv::Mat image(rows, cols, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

// A 2×3 image whose pixels are all different: value (10*r + c + 1) in every channel.
cv::Mat TwoByThree() {
  cv::Mat image(2, 3, CV_8UC3);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) image.at<cv::Vec3b>(r, c) = cv::Vec3b::all(10 * r + c + 1);
  return image;
}

cv::Point WhereIs(const cv::Mat& image, uchar value) {
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c)
      if (image.at<cv::Vec3b>(r, c)[0] == value) return {c, r};
  return {-1, -1};
}

TEST(ImageExtension, AnyCase) {
  EXPECT_TRUE(IsImageExtension("a/IMG_1.JPG"));
  EXPECT_TRUE(IsImageExtension("b.jpeg"));
  EXPECT_TRUE(IsImageExtension("c.Png"));
  EXPECT_TRUE(IsImageExtension("d.TIFF"));
  EXPECT_TRUE(IsImageExtension("e.HEIC"));
  EXPECT_TRUE(IsImageExtension("f.heif"));
  EXPECT_FALSE(IsImageExtension("notes.txt"));
  EXPECT_FALSE(IsImageExtension("movie.mov"));
  EXPECT_FALSE(IsImageExtension("jpg"));
  EXPECT_TRUE(ReadImageAppliesOrientation("x.HeIc"));
  EXPECT_FALSE(ReadImageAppliesOrientation("x.jpg"));
}

// Hand-derived from the EXIF definitions of "0th row / 0th column" for each value: where stored
// pixels (0,0) and (0,1) of a 2-row × 3-column image land, as (x, y), and the output size.
TEST(ApplyExifOrientation, AllEightValues) {
  struct Case {
    int orientation;
    cv::Point p00, p01;
    cv::Size size;
  };
  const Case cases[] = {
      {1, {0, 0}, {1, 0}, {3, 2}},  // as is
      {2, {2, 0}, {1, 0}, {3, 2}},  // mirror left-right
      {3, {2, 1}, {1, 1}, {3, 2}},  // rotate 180
      {4, {0, 1}, {1, 1}, {3, 2}},  // mirror top-bottom
      {5, {0, 0}, {0, 1}, {2, 3}},  // transpose
      {6, {1, 0}, {1, 1}, {2, 3}},  // rotate 90 clockwise
      {7, {1, 2}, {1, 1}, {2, 3}},  // transverse
      {8, {0, 2}, {0, 1}, {2, 3}},  // rotate 90 counter-clockwise
  };
  const cv::Mat stored = TwoByThree();
  for (const auto& c : cases) {
    SCOPED_TRACE("orientation " + std::to_string(c.orientation));
    const cv::Mat display = ApplyExifOrientation(stored, c.orientation);
    EXPECT_EQ(display.size(), c.size);
    EXPECT_EQ(WhereIs(display, 1), c.p00);
    EXPECT_EQ(WhereIs(display, 2), c.p01);
  }
  EXPECT_THROW(ApplyExifOrientation(stored, 9), InternalError);
}

TEST_F(ImageTest, ReadsJpegPngTiffWithAnyCase) {
  const cv::Mat image = Noise(40, 60, 1);
  ASSERT_TRUE(cv::imwrite((dir_ / "a.PNG").string(), image));
  ASSERT_TRUE(cv::imwrite((dir_ / "b.tif").string(), image));
  WriteJpeg(dir_ / "c.JPG", image, 95);
  EXPECT_EQ(cv::norm(ReadImage(dir_ / "a.PNG"), image, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(ReadImage(dir_ / "b.tif"), image, cv::NORM_INF), 0);
  const cv::Mat jpeg = ReadImage(dir_ / "c.JPG");
  ASSERT_EQ(jpeg.size(), image.size());
  EXPECT_EQ(jpeg.type(), CV_8UC3);
}

TEST_F(ImageTest, GreyPngBecomesThreeChannels) {
  cv::Mat grey(20, 30, CV_8UC1, cv::Scalar(77));
  ASSERT_TRUE(cv::imwrite((dir_ / "g.png").string(), grey));
  const cv::Mat read = ReadImage(dir_ / "g.png");
  EXPECT_EQ(read.type(), CV_8UC3);
  EXPECT_EQ(read.at<cv::Vec3b>(5, 5), cv::Vec3b::all(77));
}

TEST_F(ImageTest, WriteJpegIsAtomicAndLeavesNoTemp) {
  WriteJpeg(dir_ / "x.jpg", Noise(16, 16, 2), 90);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  EXPECT_TRUE(IsCompleteJpeg(ReadFile(dir_ / "x.jpg")));
}

TEST_F(ImageTest, TruncatedJpegIsAnErrorNamingTheFile) {
  WriteJpeg(dir_ / "full.jpg", Noise(200, 300, 3), 95);
  const std::string bytes = ReadFile(dir_ / "full.jpg");
  ASSERT_TRUE(IsCompleteJpeg(bytes));
  EXPECT_TRUE(IsCompleteJpeg(bytes + "SEFH trailer after EOI"));
  for (const double fraction : {0.6, 0.99}) {
    const std::string cut = bytes.substr(0, static_cast<size_t>(bytes.size() * fraction));
    EXPECT_FALSE(IsCompleteJpeg(cut));
    WriteFileAtomic(dir_ / "cut.jpg", cut);
    try {
      ReadImage(dir_ / "cut.jpg");
      ADD_FAILURE() << "no error for a JPEG cut at " << fraction;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("cut.jpg"), std::string::npos) << e.what();
      EXPECT_NE(e.why().find("truncated"), std::string::npos) << e.why();
    }
  }
}

TEST_F(ImageTest, GarbageAndMissingFilesAreErrors) {
  WriteFileAtomic(dir_ / "junk.png", "this is not a png");
  EXPECT_THROW(ReadImage(dir_ / "junk.png"), Error);
  WriteFileAtomic(dir_ / "junk.jpg", "this is not a jpeg");
  EXPECT_THROW(ReadImage(dir_ / "junk.jpg"), Error);
  EXPECT_THROW(ReadImage(dir_ / "missing.jpg"), Error);
  WriteFileAtomic(dir_ / "empty.heic", "");
  EXPECT_THROW(ReadImage(dir_ / "empty.heic"), Error);
}

TEST_F(ImageTest, TruncatedPngIsAnError) {
  ASSERT_TRUE(cv::imwrite((dir_ / "full.png").string(), Noise(100, 100, 4)));
  const std::string bytes = ReadFile(dir_ / "full.png");
  WriteFileAtomic(dir_ / "cut.png", bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(ReadImage(dir_ / "cut.png"), Error);
}

// Encodes `bgr` as HEIC with libheif (x265), asking libheif to store `orientation` as HEIF
// irot/imir transformations. Returns false when this libheif has no HEVC encoder.
bool WriteHeic(const fs::path& path, const cv::Mat& bgr, heif_orientation orientation) {
  if (!heif_have_encoder_for_format(heif_compression_HEVC)) return false;
  heif_image* image = nullptr;
  EXPECT_EQ(heif_image_create(bgr.cols, bgr.rows, heif_colorspace_RGB, heif_chroma_interleaved_RGB,
                              &image)
                .code,
            heif_error_Ok);
  EXPECT_EQ(heif_image_add_plane(image, heif_channel_interleaved, bgr.cols, bgr.rows, 8).code,
            heif_error_Ok);
  int stride = 0;
  uint8_t* plane = heif_image_get_plane(image, heif_channel_interleaved, &stride);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, plane, stride);
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  heif_context* ctx = heif_context_alloc();
  heif_encoder* encoder = nullptr;
  EXPECT_EQ(heif_context_get_encoder_for_format(ctx, heif_compression_HEVC, &encoder).code,
            heif_error_Ok);
  heif_encoder_set_lossy_quality(encoder, 95);
  heif_encoding_options* options = heif_encoding_options_alloc();
  options->image_orientation = orientation;
  EXPECT_EQ(heif_context_encode_image(ctx, image, encoder, options, nullptr).code, heif_error_Ok);
  EXPECT_EQ(heif_context_write_to_file(ctx, path.c_str()).code, heif_error_Ok);
  heif_encoding_options_free(options);
  heif_encoder_release(encoder);
  heif_context_free(ctx);
  heif_image_release(image);
  return true;
}

// Left half blue, right half red (BGR), 64 wide × 48 high: asymmetric so rotation is visible.
cv::Mat BlueLeftRedRight() {
  cv::Mat image(48, 64, CV_8UC3, cv::Scalar(255, 0, 0));
  image(cv::Rect(32, 0, 32, 48)).setTo(cv::Scalar(0, 0, 255));
  return image;
}

TEST_F(ImageTest, ReadsHeicWithLibheifApplyingItsRotation) {
  const cv::Mat image = BlueLeftRedRight();
  if (!WriteHeic(dir_ / "plain.HEIC", image, heif_orientation_normal)) {
    GTEST_SKIP() << "this libheif has no HEVC encoder, so no HEIC test file can be made";
  }
  const cv::Mat plain = ReadImage(dir_ / "plain.HEIC");
  ASSERT_EQ(plain.size(), image.size());
  EXPECT_LT(cv::norm(plain, image, cv::NORM_L1) / image.total() / 3, 6.0);

  // EXIF orientation 6 = rotate 90° clockwise for display: blue (left) ends up on top.
  ASSERT_TRUE(WriteHeic(dir_ / "rotated.heic", image, heif_orientation_rotate_90_cw));
  const cv::Mat rotated = ReadImage(dir_ / "rotated.heic");
  ASSERT_EQ(rotated.size(), cv::Size(48, 64));
  const cv::Vec3b top = rotated.at<cv::Vec3b>(8, 24), bottom = rotated.at<cv::Vec3b>(56, 24);
  EXPECT_GT(top[0], 200);
  EXPECT_LT(top[2], 60);
  EXPECT_GT(bottom[2], 200);
  EXPECT_LT(bottom[0], 60);
}

}  // namespace
}  // namespace handrig
