#include <gtest/gtest.h>

#include "handrig/ingest/ingest.h"

namespace handrig {
namespace {

TEST(FocalPixels, From35mmEquivalentByTheDiagonal) {
  ExifInfo exif;
  exif.focal_length_35mm = 26;
  exif.focal_length_mm = 4.2;  // ignored: the 35 mm equivalent comes first
  // 4032×3024 has a 5040 px diagonal: 26 * 5040 / 43.2666 = 3028.663.
  const FocalEstimate f = FocalPixels(exif, 4032, 3024);
  EXPECT_EQ(f.source, FocalSource::kExif35mm);
  EXPECT_NEAR(f.focal_px, 3028.663, 1e-3);
  // Invariant to a 90° rotation of the stored image.
  EXPECT_NEAR(FocalPixels(exif, 3024, 4032).focal_px, 3028.663, 1e-3);
}

TEST(FocalPixels, FromFocalPlaneResolution) {
  ExifInfo exif;
  exif.focal_length_mm = 4.0;
  exif.focal_plane_x_resolution = 18000;  // px per inch (unit absent = 2 = inch, EXIF default)
  // 4.0 mm * 18000 / 25.4 = 2834.646 px.
  FocalEstimate f = FocalPixels(exif, 4032, 3024);
  EXPECT_EQ(f.source, FocalSource::kExifFocalPlane);
  EXPECT_NEAR(f.focal_px, 2834.646, 1e-3);

  exif.focal_plane_x_resolution = 7000;  // px per cm: 4.0 mm * 700 px/mm = 2800 px
  exif.focal_plane_resolution_unit = 3;
  EXPECT_NEAR(FocalPixels(exif, 4032, 3024).focal_px, 2800.0, 1e-9);

  exif.focal_plane_x_resolution = 700;  // px per mm
  exif.focal_plane_resolution_unit = 4;
  EXPECT_NEAR(FocalPixels(exif, 4032, 3024).focal_px, 2800.0, 1e-9);

  // The camera wrote 4032×3024; this copy was halved and rotated: 2800 / 2 = 1400 px.
  exif.pixel_x_dimension = 4032;
  exif.pixel_y_dimension = 3024;
  EXPECT_NEAR(FocalPixels(exif, 1512, 2016).focal_px, 1400.0, 1e-9);
  EXPECT_NEAR(FocalPixels(exif, 2016, 1512).focal_px, 1400.0, 1e-9);
}

TEST(FocalPixels, FromSensorTable) {
  ExifInfo exif;
  exif.make = "Canon";
  exif.model = "Canon EOS 5D Mark II";  // 36.0 mm wide
  exif.focal_length_mm = 50;
  // 50 mm * 5616 px / 36 mm = 7800 px.
  const FocalEstimate f = FocalPixels(exif, 5616, 3744);
  EXPECT_EQ(f.source, FocalSource::kSensorTable);
  EXPECT_NEAR(f.focal_px, 7800.0, 1e-9);
  EXPECT_EQ(NominalSensorWidthMm("NIKON CORPORATION", "NIKON D750"), 35.9);
  EXPECT_EQ(NominalSensorWidthMm("SONY", "ILCE-7M3"), 35.6);
  EXPECT_EQ(NominalSensorWidthMm("Apple", "iPhone 11"), 5.64);
  EXPECT_FALSE(NominalSensorWidthMm("Canon", "EOS 999D").has_value());
}

TEST(FocalPixels, PriorWhenExifHasNothing) {
  // 1600×1200: diagonal 2000 px; 26 * 2000 / 43.2666 = 1201.850 px.
  FocalEstimate f = FocalPixels(ExifInfo{}, 1600, 1200);
  EXPECT_EQ(f.source, FocalSource::kPrior);
  EXPECT_NEAR(f.focal_px, 1201.850, 1e-3);
  EXPECT_NEAR(FocalPixels(ExifInfo{}, 1600, 1200, 52.0).focal_px, 2403.701, 1e-3);
  // A focal length without anything to convert it also falls back to the prior.
  ExifInfo only_mm;
  only_mm.focal_length_mm = 4.2;
  EXPECT_EQ(FocalPixels(only_mm, 1600, 1200).source, FocalSource::kPrior);
}

TEST(FocalPixels, ImplausibleValuesFallThrough) {
  ExifInfo exif;
  exif.focal_length_35mm = 2;  // 2 mm equivalent: 0.06 × diagonal, not a real lens
  exif.focal_length_mm = 4.0;
  exif.focal_plane_x_resolution = 700;
  exif.focal_plane_resolution_unit = 4;
  const FocalEstimate f = FocalPixels(exif, 4032, 3024);
  EXPECT_EQ(f.source, FocalSource::kExifFocalPlane);
  EXPECT_NEAR(f.focal_px, 2800.0, 1e-9);
  exif.focal_plane_resolution_unit = 7;  // not a defined unit
  EXPECT_EQ(FocalPixels(exif, 4032, 3024).source, FocalSource::kPrior);
}

TEST(Downscale, FactorAndFocalScale) {
  EXPECT_DOUBLE_EQ(DownscaleFactor(4032, 3024, 1600), 1600.0 / 4032);
  EXPECT_DOUBLE_EQ(DownscaleFactor(3024, 4032, 1600), 1600.0 / 4032);
  EXPECT_DOUBLE_EQ(DownscaleFactor(800, 600, 1600), 1.0);  // never upscales

  const cv::Mat stored(300, 400, CV_8UC3, cv::Scalar::all(9));
  const PreparedImage p = OrientAndDownscale(stored, 6, 200);
  EXPECT_EQ(p.image.size(), cv::Size(150, 200));  // rotated to portrait, then halved
  EXPECT_DOUBLE_EQ(p.scale, 0.5);
  const PreparedImage same = OrientAndDownscale(stored, 1, 1600);
  EXPECT_EQ(same.image.size(), cv::Size(400, 300));
  EXPECT_DOUBLE_EQ(same.scale, 1.0);
}

TEST(FindDuplicates, FirstOccurrenceWins) {
  const std::vector<int> first = FindDuplicates({"aa", "bb", "aa", "", "", "bb", "aa"});
  EXPECT_EQ(first, (std::vector<int>{-1, -1, 0, -1, -1, 1, 0}));
}

TEST(UniqueOutputNames, DistinctIgnoringCaseAndSanitised) {
  const std::vector<std::string> names =
      UniqueOutputNames({"d/a.jpg", "d/a.png", "d/A.HEIC", "d/a_2.jpg", "d/my photo (1).JPG"});
  EXPECT_EQ(names, (std::vector<std::string>{"a.jpg", "a_2.jpg", "A_3.jpg", "a_2_2.jpg",
                                             "my_photo__1_.jpg"}));
}

TEST(AssignCameraIds, SameCameraAndSizeShareAnId) {
  std::vector<IngestRecord> records(5);
  for (auto& r : records) {
    r.make = "Apple";
    r.model = "iPhone 12";
    r.width = 1600;
    r.height = 1200;
    r.focal_px = 1201.85;
  }
  records[1].width = 1200;  // portrait shot: different image size, different camera
  records[1].height = 1600;
  records[2].fate = ImageFate::kDuplicate;
  records[3].model = "iPhone 13";
  AssignCameraIds(records);
  EXPECT_EQ(records[0].camera_id, 1);
  EXPECT_EQ(records[1].camera_id, 2);
  EXPECT_EQ(records[2].camera_id, 0);
  EXPECT_EQ(records[3].camera_id, 3);
  EXPECT_EQ(records[4].camera_id, 1);
}

TEST(IngestOptions, DescribeAndCheck) {
  IngestOptions options;
  const auto fields = FieldsOf(options);
  ASSERT_EQ(fields.size(), 5u);
  EXPECT_EQ(fields[0].name, "max_image_size");
  EXPECT_EQ(fields[0].get(), "1600");
  fields[4].set("24");
  EXPECT_EQ(options.default_focal_35mm, 24.0);
  EXPECT_NO_THROW(options.Check());
  options.jpeg_quality = 0;
  EXPECT_THROW(options.Check(), InputError);
  options = IngestOptions{};
  options.min_image_size = 2000;  // larger than max_image_size
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace handrig
