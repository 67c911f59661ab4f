#include "handrig/synth/hand_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "handrig/geometry/raycast.h"

namespace handrig {
namespace {

constexpr HandPose kPoses[] = {HandPose::kFlat, HandPose::kSpread, HandPose::kCurl, HandPose::kFist,
                               HandPose::kPoint};

// Inside test by ray parity: count the surface crossings of a ray from p.
bool InsideMesh(const RayCaster& caster, const Eigen::Vector3f& p) {
  Ray ray;
  ray.origin = p;
  ray.direction = Eigen::Vector3f(0.31f, -0.42f, 0.85f).normalized();
  int crossings = 0;
  for (RayHit hit = caster.Intersect(ray); hit.hit(); hit = caster.Intersect(ray)) {
    ++crossings;
    ray.t_near = hit.distance + 1e-6f;
  }
  return crossings % 2 == 1;
}

double SignedVolume(const TriangleMesh& mesh) {
  double volume = 0;
  for (const Eigen::Vector3i& f : mesh.faces)
    volume += mesh.vertices[f[0]].cast<double>().dot(
                  mesh.vertices[f[1]].cast<double>().cross(mesh.vertices[f[2]].cast<double>())) /
              6;
  return volume;
}

HandModel TestHand(HandPose pose, Handedness side = Handedness::kRight, double scale = 1.0) {
  HandOptions options;
  options.pose = pose;
  options.side = side;
  options.scale = scale;
  options.voxel_mm = 1.0;  // coarser than the default, for test speed
  return BuildHand(options);
}

TEST(HandAnatomy, JointNamesFollowMediaPipe) {
  EXPECT_STREQ(HandJointName(0), "WRIST");
  EXPECT_STREQ(HandJointName(4), "THUMB_TIP");
  EXPECT_STREQ(HandJointName(5), "INDEX_FINGER_MCP");
  EXPECT_STREQ(HandJointName(12), "MIDDLE_FINGER_TIP");
  EXPECT_STREQ(HandJointName(17), "PINKY_MCP");
  EXPECT_STREQ(HandJointName(20), "PINKY_TIP");
  EXPECT_EQ(ParentJoint(1), 0);
  EXPECT_EQ(ParentJoint(9), 0);
  EXPECT_EQ(ParentJoint(10), 9);
  EXPECT_TRUE(IsTipJoint(8));
  EXPECT_FALSE(IsTipJoint(9));
}

TEST(HandAnatomy, MiddleFingerLengthIsTheHandLength) {
  double length = 0;
  for (int j = 9; j <= 12; ++j) length += BoneLengthMm(j);
  EXPECT_NEAR(length, kHandLengthMm, 1.0);
  // A straight middle finger in the flat pose reaches about one hand length from the wrist.
  const HandSkeleton flat = BuildSkeleton(HandPose::kFlat);
  EXPECT_NEAR(flat.joints[12].norm(), kHandLengthMm, 3.0);
}

TEST(HandAnatomy, BoneLengthsEqualTheTableInEveryPose) {
  for (HandPose pose : kPoses) {
    const HandSkeleton skeleton = BuildSkeleton(pose);
    for (int j = 1; j < kNumHandJoints; ++j)
      EXPECT_NEAR((skeleton.joints[j] - skeleton.joints[ParentJoint(j)]).norm(), BoneLengthMm(j),
                  1e-9)
          << EnumToString(pose) << " joint " << j;
  }
}

TEST(HandAnatomy, PosesFlexTheFingersByTheirAngles) {
  const HandSkeleton curl = BuildSkeleton(HandPose::kCurl);
  // Index PIP flexion: the angle between the proximal and middle phalanx.
  const Eigen::Vector3d p1 = (curl.joints[6] - curl.joints[5]).normalized();
  const Eigen::Vector3d p2 = (curl.joints[7] - curl.joints[6]).normalized();
  EXPECT_NEAR(std::acos(p1.dot(p2)) * 180 / M_PI, PoseAngles(HandPose::kCurl, 1).flexion[1], 1e-6);
  // Flexion bends toward the palm (-z in the hand frame).
  EXPECT_LT(curl.joints[8].z(), curl.joints[5].z() - 30);
}

TEST(HandModel, MeshIsWatertightOutwardAndContainsTheJoints) {
  for (HandPose pose : kPoses) {
    const HandModel hand = TestHand(pose);
    SCOPED_TRACE(EnumToString(pose));
    ASSERT_GT(hand.mesh.faces.size(), 20000u);
    EXPECT_TRUE(IsWatertight(hand.mesh));
    EXPECT_GT(SignedVolume(hand.mesh), 2e-4);  // m^3: outward faces; an adult hand is ~ 4e-4
    EXPECT_LT(SignedVolume(hand.mesh), 8e-4);
    const RayCaster caster(hand.mesh.vertices, hand.mesh.faces);
    for (int j = 0; j < kNumHandJoints; ++j)
      EXPECT_TRUE(InsideMesh(caster, hand.joints[j].cast<float>())) << HandJointName(j);
  }
}

TEST(HandModel, FingertipSurfaceIsJustBeyondTheTipJoint) {
  const HandModel hand = TestHand(HandPose::kSpread);
  const RayCaster caster(hand.mesh.vertices, hand.mesh.faces);
  for (int digit = 0; digit < kNumDigits; ++digit) {
    const int tip = DigitJoint(digit, 3);
    Ray ray;
    ray.origin = hand.joints[tip].cast<float>();
    ray.direction = (hand.joints[tip] - hand.joints[tip - 1]).normalized().cast<float>();
    const RayHit hit = caster.Intersect(ray);
    ASSERT_TRUE(hit.hit());
    EXPECT_NEAR(hit.distance, kTipInsetMm * 1e-3, 0.4e-3) << HandJointName(tip);
  }
}

TEST(HandModel, RestsOnTheTable) {
  for (HandPose pose : {HandPose::kFlat, HandPose::kFist}) {
    const HandModel hand = TestHand(pose);
    float min_z = 1;
    for (const Eigen::Vector3f& v : hand.mesh.vertices) min_z = std::min(min_z, v.z());
    EXPECT_NEAR(min_z, 0.3e-3, 1e-6);
    EXPECT_NEAR(hand.joints[0].x(), 0, 1e-12);
    EXPECT_NEAR(hand.joints[0].y(), 0, 1e-12);
  }
  // Flat: the fingers lie on the table, from the knuckles to the fingertips.
  const HandModel flat = TestHand(HandPose::kFlat);
  for (int j : {5, 9, 13, 17, 8, 12, 16, 20}) {
    // Bottom of the digit's tapered capsule at the joint; the palm pads reach below the knuckles.
    EXPECT_LT(flat.joints[j].z() - flat.radius[j], IsTipJoint(j) ? 0.004 : 0.008)
        << HandJointName(j);
    EXPECT_GT(flat.joints[j].z() - flat.radius[j], -0.001) << HandJointName(j);
  }
}

TEST(HandModel, LeftHandIsTheMirrorImage) {
  const HandModel right = TestHand(HandPose::kCurl);
  const HandModel left = TestHand(HandPose::kCurl, Handedness::kLeft);
  for (int j = 0; j < kNumHandJoints; ++j) {
    EXPECT_NEAR(left.joints[j].x(), -right.joints[j].x(), 1e-12);
    EXPECT_NEAR(left.joints[j].y(), right.joints[j].y(), 1e-12);
    EXPECT_NEAR(left.joints[j].z(), right.joints[j].z(), 1e-12);
  }
  EXPECT_LT(right.joints[4].x(), 0);  // right thumb toward -x
  EXPECT_TRUE(IsWatertight(left.mesh));
  EXPECT_NEAR(SignedVolume(left.mesh), SignedVolume(right.mesh), 1e-9);
}

TEST(HandModel, ScaleScalesEverything) {
  const HandModel small = TestHand(HandPose::kSpread, Handedness::kRight, 0.8);
  const HandModel normal = TestHand(HandPose::kSpread);
  for (int j = 1; j < kNumHandJoints; ++j)
    EXPECT_NEAR((small.joints[j] - small.joints[ParentJoint(j)]).norm(), 0.8e-3 * BoneLengthMm(j),
                1e-9);
  EXPECT_NEAR(SignedVolume(small.mesh) / SignedVolume(normal.mesh), 0.8 * 0.8 * 0.8, 0.02);
}

TEST(HandPrimitives, RoundConeMatchesTheUnionOfSpheres) {
  const HandSurface::RoundCone cone{{0, 0, 0}, {10, 2, 0}, 4, 2};
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(5, 8, 1), Eigen::Vector3d(-7, 1, 2),
                                   Eigen::Vector3d(16, 3, -1), Eigen::Vector3d(3, -6, 4)}) {
    double brute = 1e9;  // distance to the union of the interpolated spheres (exact outside)
    for (int i = 0; i <= 100000; ++i) {
      const double t = i / 100000.0;
      brute = std::min(brute, (p - (cone.a + t * (cone.b - cone.a))).norm() -
                                  (cone.ra + t * (cone.rb - cone.ra)));
    }
    EXPECT_NEAR(RoundConeDistance(p, cone), brute, 1e-6);
  }
  EXPECT_NEAR(RoundConeDistance({0, 0, 0}, cone), -4, 1e-9);
}

TEST(HandPrimitives, SmoothMinBlendsOnlyWithinItsWidth) {
  EXPECT_DOUBLE_EQ(SmoothMin(1, 5, 2), 1);
  EXPECT_DOUBLE_EQ(SmoothMin(3, 3, 2), 2.5);
  EXPECT_LT(SmoothMin(1, 2, 2), 1);
}

}  // namespace
}  // namespace handrig
