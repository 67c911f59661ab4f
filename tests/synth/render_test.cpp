#include "handrig/synth/render.h"

#include <gtest/gtest.h>

#include <memory>

#include "handrig/synth/capture.h"

namespace handrig {
namespace {

constexpr uint32_t kSeed = 5;

std::unique_ptr<SynthScene> TestScene(uint32_t seed = kSeed) {
  HandOptions hand;
  hand.pose = HandPose::kSpread;
  hand.voxel_mm = 1.0;
  return std::make_unique<SynthScene>(BuildHand(hand), seed);
}

SynthRig TestRig(const SynthScene& scene) {
  SynthOptions options;
  options.views = 6;
  options.width = 320;
  options.height = 240;
  options.seed = kSeed;
  return PlaceCameras(options, scene.HandCentre());
}

class RenderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = TestScene().release();
    rig_ = new SynthRig(TestRig(*scene_));
    views_ = new std::vector<RenderedView>;
    for (size_t i = 0; i < rig_->views.size(); ++i)
      views_->push_back(RenderView(*scene_, rig_->camera, rig_->views[i].cam_from_world, {}, i));
  }
  static void TearDownTestSuite() {
    delete views_;
    delete rig_;
    delete scene_;
  }
  static SynthScene* scene_;
  static SynthRig* rig_;
  static std::vector<RenderedView>* views_;
};
SynthScene* RenderTest::scene_ = nullptr;
SynthRig* RenderTest::rig_ = nullptr;
std::vector<RenderedView>* RenderTest::views_ = nullptr;

bool PixelOf(const Camera& camera, const Rigid3d& pose, const Eigen::Vector3d& x, int* col,
             int* row, double* depth) {
  Eigen::Vector2d pixel;
  if (!ProjectWorldPoint(camera, pose, x, &pixel, depth)) return false;
  *col = static_cast<int>(std::floor(pixel.x()));
  *row = static_cast<int>(std::floor(pixel.y()));
  return *col >= 0 && *row >= 0 && *col < camera.width && *row < camera.height;
}

bool NearMask(const cv::Mat& mask, int col, int row) {
  for (int r = std::max(0, row - 1); r <= std::min(mask.rows - 1, row + 1); ++r)
    for (int c = std::max(0, col - 1); c <= std::min(mask.cols - 1, col + 1); ++c)
      if (mask.at<uint8_t>(r, c) == 255) return true;
  return false;
}

TEST_F(RenderTest, EveryViewSeesTheHand) {
  for (const RenderedView& view : *views_) {
    EXPECT_EQ(view.bgr.cols, 320);
    EXPECT_EQ(view.bgr.rows, 240);
    const double coverage = cv::countNonZero(view.mask) / double(view.mask.total());
    EXPECT_GT(coverage, 0.01);
    EXPECT_LT(coverage, 0.5);
  }
}

TEST_F(RenderTest, JointsProjectIntoTheMaskUnlessOccluded) {
  int in_mask = 0, total = 0;
  for (size_t v = 0; v < views_->size(); ++v) {
    for (const Eigen::Vector3d& joint : scene_->hand().joints) {
      int col, row;
      double depth;
      ASSERT_TRUE(PixelOf(rig_->camera, rig_->views[v].cam_from_world, joint, &col, &row, &depth));
      ++total;
      const RenderedView& view = (*views_)[v];
      if (view.mask.at<uint8_t>(row, col) == 255) {
        ++in_mask;
        EXPECT_LT(view.depth.at(row, col), depth);  // the joint is inside: the surface is nearer
      } else if (!NearMask(view.mask, col, row)) {  // joints near the silhouette may miss by 1 px
        EXPECT_LT(view.depth.at(row, col), depth - 0.005) << "joint outside the mask, not hidden";
      }
    }
  }
  EXPECT_GT(in_mask, 0.85 * total);
}

TEST_F(RenderTest, VisibleMeshVerticesProjectIntoTheMask) {
  const TriangleMesh& mesh = scene_->hand().mesh;
  for (size_t v = 0; v < views_->size(); ++v) {
    const RenderedView& view = (*views_)[v];
    int visible = 0, in_mask = 0;
    for (size_t i = 0; i < mesh.vertices.size(); i += 7) {
      int col, row;
      double depth;
      if (!PixelOf(rig_->camera, rig_->views[v].cam_from_world, mesh.vertices[i].cast<double>(),
                   &col, &row, &depth))
        continue;
      if (std::abs(view.depth.at(row, col) - depth) > 0.002) continue;  // hidden
      ++visible;
      in_mask += view.mask.at<uint8_t>(row, col) == 255;
    }
    ASSERT_GT(visible, 500);
    EXPECT_GT(in_mask, 0.97 * visible) << "view " << v;
  }
}

TEST_F(RenderTest, DepthEqualsAnIndependentRayCastOfTheHandMesh) {
  const TriangleMesh& mesh = scene_->hand().mesh;
  const RayCaster hand_only(mesh.vertices, mesh.faces);
  int checked = 0;
  for (size_t v = 0; v < views_->size(); ++v) {
    const RenderedView& view = (*views_)[v];
    const Rigid3d& pose = rig_->views[v].cam_from_world;
    for (int row = 3; row < 240; row += 9)
      for (int col = 5; col < 320; col += 11) {
        if (view.mask.at<uint8_t>(row, col) != 255) continue;
        const Eigen::Vector3d in_camera = CameraRayFromImage(rig_->camera, {col + 0.5, row + 0.5});
        Ray ray;
        ray.origin = CameraCenter(pose).cast<float>();
        ray.direction = (pose.rotation.conjugate() * in_camera.normalized()).cast<float>();
        const RayHit hit = hand_only.Intersect(ray);
        ASSERT_TRUE(hit.hit());
        EXPECT_NEAR(view.depth.at(row, col), hit.distance / in_camera.norm(), 1e-5);
        ++checked;
      }
  }
  EXPECT_GT(checked, 30);
}

TEST_F(RenderTest, ImagesHaveShadingAndTexture) {
  // Not a flat colour: the hand region and the whole image have contrast.
  const RenderedView& view = (*views_)[0];
  cv::Mat grey;
  cv::Scalar mean, stddev;
  cv::meanStdDev(view.bgr, mean, stddev, view.mask);
  EXPECT_GT(stddev[2], 8.0);  // red channel within the hand
  cv::meanStdDev(view.bgr, mean, stddev);
  EXPECT_GT(stddev[1], 30.0);
}

TEST(Render, SameSeedGivesIdenticalBytes) {
  const auto a = TestScene(), b = TestScene();
  const SynthRig rig = TestRig(*a);
  RenderOptions options;
  const RenderedView va = RenderView(*a, rig.camera, rig.views[1].cam_from_world, options, 42);
  const RenderedView vb = RenderView(*b, rig.camera, rig.views[1].cam_from_world, options, 42);
  ASSERT_EQ(va.bgr.total(), vb.bgr.total());
  EXPECT_EQ(0, std::memcmp(va.bgr.data, vb.bgr.data, va.bgr.total() * 3));
  EXPECT_EQ(va.depth.data, vb.depth.data);
  const RenderedView other = RenderView(*a, rig.camera, rig.views[1].cam_from_world, options, 43);
  EXPECT_NE(0, std::memcmp(va.bgr.data, other.bgr.data, va.bgr.total() * 3));
}

// A second hand on the table is rendered (skin, with depth) but is not in the scanned hand's mask.
TEST(SecondHand, IsRenderedButNotMasked) {
  HandOptions scanned;
  scanned.voxel_mm = 1.5;
  HandOptions other_options = scanned;
  other_options.side = Handedness::kLeft;
  other_options.pose = HandPose::kFlat;
  HandModel other = BuildHand(other_options);
  const Eigen::Vector3d shift(-0.3, 0, 0);
  for (Eigen::Vector3f& v : other.mesh.vertices) v += shift.cast<float>();
  for (Eigen::Vector3d& j : other.joints) j += shift;
  other.offset += shift;
  const Eigen::Vector3d palm = other.joints[9];  // middle MCP
  const SynthScene scene(BuildHand(scanned), kSeed, other);
  ASSERT_TRUE(scene.other_hand().has_value());
  SynthOptions options;
  options.width = 320;
  options.height = 240;
  SynthRig rig = PlaceCameras(options, scene.HandCentre());
  const Rigid3d above = LookAt(palm + Eigen::Vector3d(0, -0.05, 0.35), palm, Eigen::Vector3d::UnitY());
  const RenderedView view = RenderView(scene, rig.camera, above, {}, 1);
  int col = 0, row = 0;
  double depth = 0;
  ASSERT_TRUE(PixelOf(rig.camera, above, palm + Eigen::Vector3d(0, 0, 0.01), &col, &row, &depth));
  EXPECT_EQ(view.mask.at<uint8_t>(row, col), 0);  // not the scanned hand
  EXPECT_GT(view.depth.at(row, col), 0.2f);        // but something is there, near the palm's top
  EXPECT_LT(std::abs(view.depth.at(row, col) - depth), 0.03);
}

}  // namespace
}  // namespace handrig
