#include "handrig/ingest/ingest.h"

#include <gtest/gtest.h>
#include <libheif/heif.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/threads.h"
#include "handrig/io/exif.h"
#include "handrig/io/image.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

class IngestTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ = fs::temp_directory_path() /
            ("handrig_ingest_test_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    fs::remove_all(root_);
    fs::create_directories(photos_dir());
  }
  void TearDown() override { fs::remove_all(root_); }

  fs::path photos_dir() const { return root_ / "photos"; }
  fs::path out_dir() const { return root_ / "images"; }

  // A noise image (distinct per seed) written with OpenCV; JPEGs also get phone-like EXIF.
  fs::path Photo(const std::string& name, int seed, int width = 640, int height = 480,
                 int orientation = 1) {
    cv::Mat image(height, width, CV_8UC3);
    cv::RNG(seed).fill(image, cv::RNG::UNIFORM, 0, 256);
    return Photo(name, image, orientation);
  }
  fs::path Photo(const std::string& name, const cv::Mat& image, int orientation) {
    const fs::path path = photos_dir() / name;
    EXPECT_TRUE(cv::imwrite(path.string(), image));
    if (IsJpeg(path)) {
      ExifInfo exif;
      exif.make = "Apple";
      exif.model = "iPhone 12";
      exif.orientation = orientation;
      exif.focal_length_35mm = 26;
      WriteExif(path, exif);
    }
    return path;
  }
  static bool IsJpeg(const fs::path& path) {
    const std::string ext = path.extension().string();
    return ext == ".jpg" || ext == ".JPG";
  }
  fs::path Corrupt(const std::string& name, int seed) {
    const fs::path path = Photo(name, seed);
    const std::string bytes = ReadFile(path);
    WriteFileAtomic(path, bytes.substr(0, bytes.size() / 2));
    return path;
  }
  fs::path root_;
};

const IngestRecord& RecordOf(const IngestSummary& s, const std::string& filename) {
  for (const auto& r : s.records)
    if (r.source.filename() == filename) return r;
  throw std::runtime_error("no record for " + filename);
}

TEST_F(IngestTest, MixedFolderGivesTheRightFates) {
  for (int i = 0; i < 8; ++i) Photo("IMG_000" + std::to_string(i) + ".jpg", 100 + i);
  fs::copy_file(photos_dir() / "IMG_0003.jpg", photos_dir() / "IMG_0003_copy.jpg");
  Corrupt("broken.jpg", 7);
  Photo("tiny.jpg", 8, 100, 80);
  WriteFileAtomic(photos_dir() / "notes.txt", "hello");
  std::vector<fs::path> inputs = ListPhotos(photos_dir());
  EXPECT_EQ(inputs.size(), 11u);                 // notes.txt is not listed...
  inputs.push_back(photos_dir() / "notes.txt");  // ...but is recorded when passed in

  const IngestSummary s = IngestPhotos(inputs, IngestOptions{}, out_dir());
  ASSERT_EQ(s.records.size(), 12u);
  EXPECT_EQ(s.NumUsed(), 8);
  EXPECT_EQ(s.NumCameras(), 1);
  EXPECT_EQ(RecordOf(s, "IMG_0003_copy.jpg").fate, ImageFate::kDuplicate);
  EXPECT_NE(RecordOf(s, "IMG_0003_copy.jpg").reason.find("IMG_0003.jpg"), std::string::npos);
  EXPECT_EQ(RecordOf(s, "IMG_0003.jpg").fate, ImageFate::kUsed);
  EXPECT_EQ(RecordOf(s, "broken.jpg").fate, ImageFate::kUnreadable);
  EXPECT_EQ(RecordOf(s, "tiny.jpg").fate, ImageFate::kTooSmall);
  EXPECT_NE(RecordOf(s, "tiny.jpg").reason.find("100x80"), std::string::npos);
  EXPECT_EQ(RecordOf(s, "notes.txt").fate, ImageFate::kNotAnImage);

  const IngestRecord& used = RecordOf(s, "IMG_0005.jpg");
  EXPECT_EQ(used.output_name, "IMG_0005.jpg");
  EXPECT_EQ(used.width, 640);
  EXPECT_EQ(used.height, 480);
  EXPECT_EQ(used.make, "Apple");
  EXPECT_EQ(used.focal_source, FocalSource::kExif35mm);
  EXPECT_NEAR(used.focal_px, 26 * 800 / kFullFrameDiagonalMm, 1e-9);  // 640×480: 800 px diagonal
  EXPECT_EQ(used.camera_id, 1);
  int written = 0;
  for (const auto& e : fs::directory_iterator(out_dir())) written += e.is_regular_file();
  EXPECT_EQ(written, 8);
  // The written JPEGs carry no EXIF.
  EXPECT_EQ(ReadExif(out_dir() / "IMG_0005.jpg"), ExifInfo{});
}

TEST_F(IngestTest, TooFewUsableIsAnInputErrorCountingReasons) {
  for (int i = 0; i < 3; ++i) Photo("good" + std::to_string(i) + ".jpg", i);
  for (int i = 0; i < 5; ++i) Corrupt("bad" + std::to_string(i) + ".jpg", 10 + i);
  try {
    IngestPhotos(ListPhotos(photos_dir()), IngestOptions{}, out_dir());
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("3 usable of 8 photos"), std::string::npos) << what;
    EXPECT_NE(what.find("5 unreadable (bad0.jpg, bad1.jpg, bad2.jpg, bad3.jpg, bad4.jpg)"),
              std::string::npos)
        << what;
    EXPECT_NE(e.hint().find("at least 8"), std::string::npos) << e.hint();
  }
}

TEST_F(IngestTest, OrientationSixIsAppliedToPixelsAndSize) {
  // 640×480 grey with a red 60×60 square at the stored top-left corner.
  cv::Mat stored(480, 640, CV_8UC3, cv::Scalar::all(128));
  stored(cv::Rect(0, 0, 60, 60)).setTo(cv::Scalar(0, 0, 255));
  Photo("rotated.jpg", stored, 6);
  Photo("other.jpg", 2);
  IngestOptions options;
  options.min_images = 2;
  const IngestSummary s = IngestPhotos(ListPhotos(photos_dir()), options, out_dir());
  const IngestRecord& r = RecordOf(s, "rotated.jpg");
  EXPECT_EQ(r.exif_orientation, 6);
  EXPECT_EQ(r.source_width, 640);
  EXPECT_EQ(r.source_height, 480);
  EXPECT_EQ(r.width, 480);
  EXPECT_EQ(r.height, 640);
  EXPECT_NE(r.camera_id, RecordOf(s, "other.jpg").camera_id);  // portrait vs landscape
  const cv::Mat written = ReadImage(out_dir() / r.output_name);
  ASSERT_EQ(written.size(), cv::Size(480, 640));
  // Rotating 90° clockwise takes the stored top-left corner to the display top-right.
  const cv::Scalar top_right = cv::mean(written(cv::Rect(480 - 50, 5, 40, 40)));
  const cv::Scalar top_left = cv::mean(written(cv::Rect(5, 5, 40, 40)));
  const cv::Scalar bottom_left = cv::mean(written(cv::Rect(5, 640 - 50, 40, 40)));
  EXPECT_GT(top_right[2], 230);
  EXPECT_LT(top_right[0], 25);
  EXPECT_NEAR(top_left[2], 128, 5);
  EXPECT_NEAR(bottom_left[2], 128, 5);
}

// The TIFF-structured EXIF (after "Exif\0\0") of a JPEG.
std::string ExifTiffOf(const fs::path& jpeg) {
  const std::string bytes = ReadFile(jpeg);
  const size_t at = bytes.find(std::string("Exif\0\0", 6));
  if (at == std::string::npos || at < 4) return {};
  const size_t length = (size_t{static_cast<unsigned char>(bytes[at - 2])} << 8) |
                        static_cast<unsigned char>(bytes[at - 1]);
  return bytes.substr(at + 6, length - 2 - 6);
}

// Writes `bgr` as HEIC with irot/imir for `orientation` and the given EXIF block, like a phone.
void WriteHeic(const fs::path& path, const cv::Mat& bgr, heif_orientation orientation,
               const std::string& exif_tiff) {
  heif_image* image = nullptr;
  heif_image_create(bgr.cols, bgr.rows, heif_colorspace_RGB, heif_chroma_interleaved_RGB, &image);
  heif_image_add_plane(image, heif_channel_interleaved, bgr.cols, bgr.rows, 8);
  int stride = 0;
  uint8_t* plane = heif_image_get_plane(image, heif_channel_interleaved, &stride);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, plane, stride);
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  heif_context* ctx = heif_context_alloc();
  heif_encoder* encoder = nullptr;
  heif_context_get_encoder_for_format(ctx, heif_compression_HEVC, &encoder);
  heif_encoder_set_lossy_quality(encoder, 95);
  heif_encoding_options* options = heif_encoding_options_alloc();
  options->image_orientation = orientation;
  heif_image_handle* handle = nullptr;
  EXPECT_EQ(heif_context_encode_image(ctx, image, encoder, options, &handle).code, heif_error_Ok);
  heif_context_add_exif_metadata(ctx, handle, exif_tiff.data(), static_cast<int>(exif_tiff.size()));
  EXPECT_EQ(heif_context_write_to_file(ctx, path.c_str()).code, heif_error_Ok);
  heif_image_handle_release(handle);
  heif_encoding_options_free(options);
  heif_encoder_release(encoder);
  heif_context_free(ctx);
  heif_image_release(image);
}

TEST_F(IngestTest, HeicIsRotatedOnceByLibheifNotAgainByExif) {
  if (!heif_have_encoder_for_format(heif_compression_HEVC)) {
    GTEST_SKIP() << "this libheif has no HEVC encoder, so no HEIC test file can be made";
  }
  Photo("donor.jpg", 1, 64, 48, 6);  // EXIF: Apple iPhone 12, orientation 6, 26 mm equivalent
  const std::string exif = ExifTiffOf(photos_dir() / "donor.jpg");
  fs::remove(photos_dir() / "donor.jpg");
  cv::Mat stored(48, 64, CV_8UC3, cv::Scalar::all(128));  // red square at the stored top-left
  stored(cv::Rect(0, 0, 16, 16)).setTo(cv::Scalar(0, 0, 255));
  WriteHeic(photos_dir() / "IMG_0001.HEIC", stored, heif_orientation_rotate_90_cw, exif);
  Photo("IMG_0002.jpg", 2, 64, 48);
  IngestOptions options;
  options.min_images = 2;
  options.min_image_size = 16;
  const IngestSummary s = IngestPhotos(ListPhotos(photos_dir()), options, out_dir());
  const IngestRecord& r = RecordOf(s, "IMG_0001.HEIC");
  ASSERT_EQ(r.fate, ImageFate::kUsed) << r.reason;
  EXPECT_EQ(r.output_name, "IMG_0001.jpg");
  EXPECT_EQ(r.exif_orientation, 6);
  EXPECT_EQ(r.model, "iPhone 12");
  EXPECT_EQ(r.focal_source, FocalSource::kExif35mm);
  EXPECT_NEAR(r.focal_px, 26 * 80 / kFullFrameDiagonalMm, 1e-9);  // 64×48: 80 px diagonal
  EXPECT_EQ(r.width, 48);                                         // rotated once: portrait
  EXPECT_EQ(r.height, 64);
  const cv::Mat written = ReadImage(out_dir() / r.output_name);
  const cv::Scalar top_right = cv::mean(written(cv::Rect(48 - 12, 2, 10, 10)));
  EXPECT_GT(top_right[2], 200);
  EXPECT_LT(top_right[0], 60);
}

TEST_F(IngestTest, UppercaseJpgAndPngAcceptedWithDistinctNames) {
  Photo("a.jpg", 1);
  Photo("a.png", 2);
  Photo("B.JPG", 3);
  IngestOptions options;
  options.min_images = 3;
  const IngestSummary s = IngestPhotos(ListPhotos(photos_dir()), options, out_dir());
  ASSERT_EQ(s.NumUsed(), 3);
  // Sorted by path: "B.JPG" < "a.jpg" < "a.png".
  EXPECT_EQ(s.records[0].output_name, "B.jpg");
  EXPECT_EQ(s.records[1].output_name, "a.jpg");
  EXPECT_EQ(s.records[2].output_name, "a_2.jpg");
  EXPECT_EQ(s.records[2].focal_source, FocalSource::kPrior);  // the PNG has no EXIF
  EXPECT_TRUE(fs::exists(out_dir() / "a_2.jpg"));
}

TEST_F(IngestTest, DownscalesAndScalesTheFocal) {
  Photo("big.jpg", 1, 2000, 1500);
  Photo("big2.jpg", 2, 2000, 1500);
  IngestOptions options;
  options.min_images = 2;
  options.max_image_size = 1000;
  const IngestSummary s = IngestPhotos(ListPhotos(photos_dir()), options, out_dir());
  const IngestRecord& r = s.records[0];
  EXPECT_EQ(r.width, 1000);
  EXPECT_EQ(r.height, 750);
  // 26 mm equivalent on 2000×1500 (2500 px diagonal), halved: 26 * 1250 / 43.2666 = 751.16 px.
  EXPECT_NEAR(r.focal_px, 751.157, 1e-3);
  EXPECT_EQ(ReadImage(out_dir() / r.output_name).size(), cv::Size(1000, 750));
}

TEST_F(IngestTest, ResultDoesNotDependOnThreadCount) {
  for (int i = 0; i < 9; ++i) Photo("p" + std::to_string(i) + ".jpg", i, 400, 320, 1 + i % 8);
  IngestOptions options;
  SetNumThreads(1);
  const IngestSummary one = IngestPhotos(ListPhotos(photos_dir()), options, root_ / "one");
  SetNumThreads(4);
  const IngestSummary four = IngestPhotos(ListPhotos(photos_dir()), options, root_ / "four");
  SetNumThreads(0);
  EXPECT_EQ(one.records, four.records);
  EXPECT_EQ(ReadFile(root_ / "one/p3.jpg"), ReadFile(root_ / "four/p3.jpg"));
}

TEST_F(IngestTest, JsonRoundTrip) {
  for (int i = 0; i < 8; ++i) Photo("IMG_" + std::to_string(i) + ".jpg", i, 400, 320, 1 + i % 8);
  Corrupt("zz.jpg", 3);
  const IngestSummary s = IngestPhotos(ListPhotos(photos_dir()), IngestOptions{}, out_dir());
  const nlohmann::json j = ToJson(s);
  EXPECT_EQ(j.at("num_used"), 8);
  EXPECT_EQ(j.at("images").at(0).at("fate"), "used");
  EXPECT_EQ(j.at("images").at(8).at("fate"), "unreadable");
  EXPECT_EQ(j.at("images").at(0).at("focal_source"), "exif_35mm");
  const IngestSummary back = IngestSummaryFromJson(nlohmann::json::parse(j.dump()));
  EXPECT_EQ(back.records, s.records);
  nlohmann::json bad = j;
  bad["images"][0]["fate"] = "eaten";
  EXPECT_THROW(IngestSummaryFromJson(bad), Error);
  EXPECT_THROW(IngestSummaryFromJson(nlohmann::json::object()), Error);
}

TEST_F(IngestTest, EmptyOrMissingFolder) {
  try {
    ListPhotos(photos_dir());
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no photos in"), std::string::npos);
    EXPECT_NE(e.hint().find(".heic"), std::string::npos);
  }
  WriteFileAtomic(photos_dir() / "readme.md", "x");
  WriteFileAtomic(photos_dir() / "._IMG_1.JPG", "macOS resource fork");
  EXPECT_THROW(ListPhotos(photos_dir()), InputError);
  EXPECT_THROW(ListPhotos(root_ / "nope"), InputError);
  EXPECT_THROW(IngestPhotos({}, IngestOptions{}, out_dir()), InputError);
}

TEST_F(IngestTest, ListPhotosIsSortedAndNotRecursive) {
  Photo("c.JPEG", 1);
  Photo("a.jpg", 2);
  Photo("b.TIF", 3);
  fs::create_directories(photos_dir() / "sub");
  cv::imwrite((photos_dir() / "sub/d.jpg").string(), cv::Mat(10, 10, CV_8UC3));
  const std::vector<fs::path> list = ListPhotos(photos_dir());
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0].filename(), "a.jpg");
  EXPECT_EQ(list[1].filename(), "b.TIF");
  EXPECT_EQ(list[2].filename(), "c.JPEG");
}

}  // namespace
}  // namespace handrig
