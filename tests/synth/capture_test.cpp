#include "handrig/synth/capture.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "handrig/core/files.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/exif.h"
#include "handrig/io/image.h"
#include "handrig/io/ply.h"
#include "handrig/synth/render.h"

namespace handrig {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(HANDRIG_BINARY_DIR) / "test_tmp" / name;
  std::filesystem::remove_all(dir);
  return dir;
}

SynthOptions TinyOptions() {
  SynthOptions options;
  options.views = 6;
  options.width = 320;
  options.height = 240;
  options.seed = 3;
  options.mesh_voxel_mm = 1.0;
  return options;
}

TEST(Synth, OptionsAreDescribedAndChecked) {
  SynthOptions options;
  const std::vector<Field> fields = FieldsOf(options);
  ASSERT_GE(fields.size(), 15u);
  for (const Field& f : fields)
    if (f.name == "pose") f.set("curl");
  EXPECT_EQ(options.pose, HandPose::kCurl);
  EXPECT_NO_THROW(options.Check());
  options.views = 0;
  EXPECT_THROW(options.Check(), InputError);
}

TEST(Synth, FocalFrom35mmEquivalent) {
  EXPECT_NEAR(FocalPixelsFrom35mm(26, 1600, 1200), 26 * 2000 / 43.27, 1e-9);
}

TEST(Synth, CamerasLookAtTheHandFromRings) {
  SynthOptions options;
  const Eigen::Vector3d target(0, 0.08, 0.02);
  const SynthRig rig = PlaceCameras(options, target);
  ASSERT_EQ(rig.views.size(), 40u);
  int rotated = 0;
  for (const SynthView& view : rig.views) {
    const Eigen::Vector3d centre = CameraCenter(view.cam_from_world);
    const double distance = (centre - target).norm();
    EXPECT_GE(distance, options.min_distance - 1e-9);
    EXPECT_LE(distance, options.max_distance + 1e-9);
    const double elevation = std::asin((centre - target).z() / distance) * 180 / M_PI;
    EXPECT_GT(elevation, 25);
    EXPECT_LT(elevation, 75);
    // The target is near the image centre (aim jitter of a few centimetres).
    Eigen::Vector2d pixel;
    ASSERT_TRUE(ProjectWorldPoint(rig.camera, view.cam_from_world, target, &pixel));
    EXPECT_LT((pixel - Eigen::Vector2d(800, 600)).norm(), 200);
    rotated += view.stored_rotated;
  }
  EXPECT_EQ(rotated, 10);
}

TEST(Synth, ViewsWithoutTheHandArePannedAwayFromIt) {
  SynthOptions options;
  options.views = 20;
  options.no_hand_fraction = 0.2;
  const Eigen::Vector3d target(0, 0.08, 0.02);
  options.no_hand_fraction = 0;
  const SynthRig all = PlaceCameras(options, target);
  options.no_hand_fraction = 0.2;
  const SynthRig rig = PlaceCameras(options, target);
  ASSERT_EQ(rig.views.size(), 20u);
  int without = 0;
  for (size_t i = 0; i < rig.views.size(); ++i) {
    const SynthView& view = rig.views[i];
    // Same place as without panning: only the direction changes.
    EXPECT_LT(
        (CameraCenter(view.cam_from_world) - CameraCenter(all.views[i].cam_from_world)).norm(),
        1e-9);
    if (view.hand_in_frame) continue;
    ++without;
    // Points of a 0.14 m sphere around the target are all outside the image (or behind).
    for (int k = 0; k < 200; ++k) {
      const double z = -1 + 2 * (k + 0.5) / 200, a = k * 2.399963;
      const Eigen::Vector3d p =
          target + 0.14 * Eigen::Vector3d(std::sqrt(1 - z * z) * std::cos(a),
                                          std::sqrt(1 - z * z) * std::sin(a), z);
      Eigen::Vector2d pixel;
      if (!ProjectWorldPoint(rig.camera, view.cam_from_world, p, &pixel)) continue;
      EXPECT_TRUE(pixel.x() < 0 || pixel.x() >= options.width || pixel.y() < 0 ||
                  pixel.y() >= options.height)
          << view.name << " " << pixel.transpose();
    }
  }
  EXPECT_EQ(without, 4);
}

class CaptureTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(TempDir("synth_capture"));
    summary_ = GenerateCapture(TinyOptions(), *dir_);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::filesystem::path* dir_;
  static SynthSummary summary_;
};
std::filesystem::path* CaptureTest::dir_ = nullptr;
SynthSummary CaptureTest::summary_;

TEST_F(CaptureTest, GroundTruthRoundTripsThroughTheReaders) {
  const std::filesystem::path gt = *dir_ / "gt";
  const SparseModel model = ReadSparseModel(gt);
  ASSERT_EQ(model.cameras.size(), 1u);
  ASSERT_EQ(model.images.size(), 6u);
  const Camera& camera = model.cameras.at(1);
  EXPECT_EQ(camera.model, CameraModel::kSimpleRadial);
  EXPECT_EQ(camera.width, 320);
  EXPECT_EQ(camera.height, 240);
  EXPECT_NEAR(camera.params[0], FocalPixelsFrom35mm(26, 320, 240), 1e-6);
  EXPECT_TRUE(model.points.empty());
  const TriangleMesh mesh = ReadPlyMesh(gt / "hand_mesh.ply");
  EXPECT_EQ(mesh.faces.size(), summary_.hand_triangles);
  const nlohmann::json joints = ReadJson(gt / "joints.json");
  ASSERT_EQ(joints["joints"].size(), 21u);
  EXPECT_EQ(joints["joints"][8]["name"], "INDEX_FINGER_TIP");
  EXPECT_EQ(joints["hand"], "right");
  EXPECT_EQ(joints["pose"], "spread");
  EXPECT_TRUE(std::filesystem::exists(gt / "README.txt"));
  for (const auto& [id, image] : model.images) {
    const std::string stem = std::filesystem::path(image.name).stem().string();
    const FloatMap depth = ReadColmapMap(gt / "depth" / (stem + ".bin"));
    EXPECT_EQ(depth.width, 320);
    EXPECT_EQ(depth.height, 240);
    const cv::Mat mask =
        cv::imread((gt / "masks" / (stem + ".png")).string(), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(mask.type(), CV_8UC1);
    EXPECT_EQ(mask.cols, 320);
    EXPECT_GT(cv::countNonZero(mask), 100);
  }
}

TEST_F(CaptureTest, PhotosCarryExifAndSomeNeedRotation) {
  int rotated = 0;
  for (int i = 0; i < 6; ++i) {
    const std::filesystem::path path = *dir_ / "images" / ("view_00" + std::to_string(i) + ".jpg");
    const ExifInfo exif = ReadExif(path);
    EXPECT_EQ(exif.make, "handrig");
    EXPECT_EQ(exif.model, "synthphone");
    ASSERT_TRUE(exif.focal_length_mm && exif.focal_length_35mm);
    EXPECT_NEAR(*exif.focal_length_mm, 4.3, 1e-6);
    EXPECT_NEAR(*exif.focal_length_35mm, 26, 1e-6);
    const cv::Mat stored = ReadImage(path);
    if (exif.orientation == 6) {
      ++rotated;
      EXPECT_EQ(stored.cols, 240);
      EXPECT_EQ(stored.rows, 320);
    } else {
      EXPECT_EQ(exif.orientation, 1);
      EXPECT_EQ(stored.cols, 320);
    }
    const cv::Mat display = ApplyExifOrientation(stored, exif.orientation);
    EXPECT_EQ(display.cols, 320);
    EXPECT_EQ(display.rows, 240);
  }
  EXPECT_EQ(rotated, 2);  // round(0.25 * 6)
}

// The display image (after EXIF orientation) is the render of the ground-truth camera.
TEST_F(CaptureTest, DisplayOrientationMatchesTheGroundTruthCamera) {
  const SynthOptions options = TinyOptions();
  HandOptions hand;
  hand.pose = options.pose;
  hand.voxel_mm = options.mesh_voxel_mm;
  const SynthScene scene(BuildHand(hand), options.seed);
  const SparseModel model = ReadSparseModel(*dir_ / "gt");
  for (const auto& [id, image] : model.images) {
    const std::filesystem::path path = *dir_ / "images" / image.name;
    const cv::Mat display = ApplyExifOrientation(ReadImage(path), ReadExif(path).orientation);
    Rigid3d pose;
    pose.rotation = image.cam_from_world_rotation;
    pose.translation = image.cam_from_world_translation;
    const RenderedView view = RenderView(scene, model.cameras.at(1), pose, {}, id + 100);
    cv::Mat diff;
    cv::absdiff(display, view.bgr, diff);
    EXPECT_LT(cv::mean(diff)[1], 12) << image.name;  // JPEG, noise and a different sample seed
  }
}

TEST_F(CaptureTest, RefusesToOverwrite) {
  EXPECT_THROW(GenerateCapture(TinyOptions(), *dir_), InputError);
}

// Photos of something that is not a hand: the same table and cameras, no hand pixel anywhere.
TEST(Synth, SceneWithoutTheHandHasNoHandPixelsAndNoHandGroundTruth) {
  const std::filesystem::path dir = TempDir("synth_no_hand");
  SynthOptions options = TinyOptions();
  options.views = 3;
  options.hand_in_scene = false;
  options.write_depth = false;
  const SynthSummary summary = GenerateCapture(options, dir);
  EXPECT_EQ(summary.views_without_hand, 3);
  for (int i = 0; i < 3; ++i) {
    const std::string stem = "view_00" + std::to_string(i);
    const cv::Mat mask =
        cv::imread((dir / "gt" / "masks" / (stem + ".png")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(mask.empty());
    EXPECT_EQ(cv::countNonZero(mask), 0) << stem;
    EXPECT_FALSE(ReadImage(dir / "images" / (stem + ".jpg")).empty());
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "gt" / "hand_mesh.ply"));
  EXPECT_FALSE(std::filesystem::exists(dir / "gt" / "joints.json"));
  EXPECT_TRUE(std::filesystem::exists(dir / "gt" / "images.txt"));
}

}  // namespace
}  // namespace handrig
