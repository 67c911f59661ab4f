#include "handrig/sfm/view_graph.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "handrig/geometry/camera.h"

namespace handrig {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

struct TwoViews {
  Camera camera;
  Rigid3d pose1, pose2;
  std::vector<Eigen::Vector2d> kp1, kp2;
  DbTwoViewGeometry geometry;
};

TwoViews MakeTwoViews(unsigned seed, bool planar) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::normal_distribution<double> noise(0, 0.1);  // px
  TwoViews v;
  v.camera = MakeCamera(CameraModel::kSimpleRadial, 1600, 1200, 1200, {800, 600});
  v.pose1 = LookAt({0.3, -0.2, 0.35}, {0, 0, 0}, Eigen::Vector3d::UnitZ());
  v.pose2 = LookAt({0.1, -0.35, 0.3}, {0.02, 0, 0}, Eigen::Vector3d::UnitZ());
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d x(0.1 * uniform(rng), 0.1 * uniform(rng),
                            planar && k % 5 != 0 ? 0.0 : 0.03 * (1 + uniform(rng)));
    Eigen::Vector2d p1, p2;
    if (!ProjectWorldPoint(v.camera, v.pose1, x, &p1) ||
        !ProjectWorldPoint(v.camera, v.pose2, x, &p2))
      continue;
    v.kp1.push_back(p1 + Eigen::Vector2d(noise(rng), noise(rng)));
    v.kp2.push_back(p2 + Eigen::Vector2d(noise(rng), noise(rng)));
    v.geometry.inliers.emplace_back(v.kp1.size() - 1, v.kp2.size() - 1);
  }
  const Rigid3d rel = v.pose2 * v.pose1.Inverse();
  v.geometry.image_id1 = 1;
  v.geometry.image_id2 = 2;
  v.geometry.E = Skew(rel.translation.normalized()) * rel.rotation.toRotationMatrix();
  return v;
}

void ExpectPose(const TwoViews& v, const ImagePair& pair) {
  const Rigid3d rel = v.pose2 * v.pose1.Inverse();
  // A 0.2 m baseline at 0.4 m with 0.1 px noise: single-pair rotations come out within ~0.1 deg.
  EXPECT_LT(RotationAngleDeg(pair.rotation.transpose() * rel.rotation.toRotationMatrix()), 0.2);
  EXPECT_GT(pair.direction.dot(rel.translation.normalized()), std::cos(M_PI / 180));
  EXPECT_GT(pair.inliers.size(), 0.95 * v.geometry.inliers.size());
}

TEST(RelativePose, FromEssentialMatrix) {
  const TwoViews v = MakeTwoViews(1, false);
  ImagePair pair;
  ASSERT_TRUE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
  ExpectPose(v, pair);
}

TEST(RelativePose, FromFundamentalMatrixAndFocalPrior) {
  TwoViews v = MakeTwoViews(2, false);
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k << 1200, 0, 800, 0, 1200, 600, 0, 0, 1;
  v.geometry.F = k.inverse().transpose() * v.geometry.E * k.inverse();
  v.geometry.E.setZero();
  ImagePair pair;
  ASSERT_TRUE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
  ExpectPose(v, pair);
}

TEST(RelativePose, MostlyPlanarScene) {
  const TwoViews v = MakeTwoViews(3, true);
  ImagePair pair;
  ASSERT_TRUE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
  ExpectPose(v, pair);
}

// A table covered by a repeated texture (a printed cloth whose motif repeats, turned and shifted):
// image 2 sees `shifted` of the table's points at the place of their copy, as SIFT matching does
// on a repeated motif; `planar` table points and `raised` points of the hand are matched
// correctly. The copy's matches are those of a virtual camera 2 moved and turned about the
// table's normal: a pose with a wrong rotation that they all support.
// The defaults: more matches on the shifted copy than correct ones, as on hand24's worst pairs.
struct RepeatedTexture {
  int planar = 100, shifted = 200, raised = 40;
  Eigen::Vector3d shift{0.035, 0.01, 0};  // from a point of the motif to its copy, metres
  double turn_deg = 25;                   // and the copy's turn about the table's normal
};

TwoViews MakeRepeatedTexturePair(const Rigid3d& pose1, const Rigid3d& pose2,
                                 const RepeatedTexture& scene, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::normal_distribution<double> noise(0, 0.2);  // px
  TwoViews v;
  v.camera = MakeCamera(CameraModel::kSimpleRadial, 1600, 1200, 1200, {800, 600});
  v.pose1 = pose1;
  v.pose2 = pose2;
  const auto add = [&](const Eigen::Vector3d& x1, const Eigen::Vector3d& x2) {
    Eigen::Vector2d p1, p2;
    if (!ProjectWorldPoint(v.camera, v.pose1, x1, &p1) ||
        !ProjectWorldPoint(v.camera, v.pose2, x2, &p2))
      return;
    v.kp1.push_back(p1 + Eigen::Vector2d(noise(rng), noise(rng)));
    v.kp2.push_back(p2 + Eigen::Vector2d(noise(rng), noise(rng)));
    v.geometry.inliers.emplace_back(v.kp1.size() - 1, v.kp2.size() - 1);
  };
  const auto on_table = [&]() {
    return Eigen::Vector3d(0.12 * uniform(rng), 0.12 * uniform(rng), 0);
  };
  for (int k = 0; k < scene.planar; ++k) {
    const Eigen::Vector3d x = on_table();
    add(x, x);
  }
  for (int k = 0; k < scene.shifted; ++k) {
    const Eigen::Vector3d x = on_table();
    add(x,
        Eigen::AngleAxisd(scene.turn_deg * M_PI / 180, Eigen::Vector3d::UnitZ()) * x + scene.shift);
  }
  for (int k = 0; k < scene.raised; ++k) {
    const Eigen::Vector3d x(0.04 * uniform(rng), 0.06 * uniform(rng), 0.025 * (1.2 + uniform(rng)));
    add(x, x);
  }
  v.geometry.image_id1 = 1;
  v.geometry.image_id2 = 2;
  return v;
}

Rigid3d RingCamera(double azimuth_deg, double elevation_deg, double distance) {
  const double a = azimuth_deg * M_PI / 180, e = elevation_deg * M_PI / 180;
  const Eigen::Vector3d eye =
      distance * Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
  return LookAt(eye, {0, 0, 0.01}, Eigen::Vector3d::UnitZ());
}

double RotationErrorDeg(const Eigen::Matrix3d& estimate, const Rigid3d& pose1,
                        const Rigid3d& pose2) {
  const Rigid3d rel = pose2 * pose1.Inverse();
  return RotationAngleDeg(estimate.transpose() * rel.rotation.toRotationMatrix());
}

// The copy's matches outnumber the correct ones: the pose with the most inliers is the copy's, and
// the true one must be among the alternatives.
TEST(RelativePose, RepeatedTextureKeepsTheTruePoseAsAnAlternative) {
  const Rigid3d pose1 = RingCamera(10, 40, 0.35), pose2 = RingCamera(45, 55, 0.32);
  const TwoViews v = MakeRepeatedTexturePair(pose1, pose2, {}, 5);
  ImagePair pair;
  ASSERT_TRUE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
  EXPECT_GT(RotationErrorDeg(pair.rotation, pose1, pose2), 1);
  double best_error = RotationErrorDeg(pair.rotation, pose1, pose2);
  for (const RelativePose& a : pair.alternatives)
    best_error = std::min(best_error, RotationErrorDeg(a.rotation, pose1, pose2));
  EXPECT_LT(best_error, 0.3);
}

// Three cameras: the pair (1, 2) is fooled by the repeated texture, (1, 3) and (2, 3) are not;
// the triangle chooses the true pose of (1, 2), whose inliers then leave out the shifted matches.
TEST(ChooseAlternativesByLoops, TheTriangleChoosesTheTruePose) {
  const Rigid3d poses[3] = {RingCamera(10, 40, 0.35), RingCamera(45, 55, 0.32),
                            RingCamera(80, 45, 0.34)};
  RepeatedTexture clean;
  clean.shifted = 0;
  clean.raised = 60;
  ViewGraph graph;
  const std::pair<int, int> edges[3] = {{0, 1}, {0, 2}, {1, 2}};
  size_t correct_matches_12 = 0;
  for (const auto& [a, b] : edges) {
    const bool fooled = a == 0 && b == 1;
    const TwoViews v =
        MakeRepeatedTexturePair(poses[a], poses[b], fooled ? RepeatedTexture{} : clean, 11 + a + b);
    if (fooled) correct_matches_12 = RepeatedTexture{}.planar + RepeatedTexture{}.raised;
    ImagePair pair;
    DbTwoViewGeometry g = v.geometry;
    g.image_id1 = a + 1;
    g.image_id2 = b + 1;
    ASSERT_TRUE(EstimateRelativePose(g, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
    graph.pairs.push_back(pair);
  }
  ASSERT_GT(RotationErrorDeg(graph.pairs[0].rotation, poses[0], poses[1]), 1)
      << "the test needs a pair whose best pose is the repeated texture's";
  EXPECT_EQ(ChooseAlternativesByLoops(&graph, 5), 1);
  for (int e = 0; e < 3; ++e)
    EXPECT_LT(
        RotationErrorDeg(graph.pairs[e].rotation, poses[edges[e].first], poses[edges[e].second]),
        0.3);
  // The shifted matches come after the planar ones: at most a few lie near the true epipolar
  // lines.
  const RepeatedTexture fooling;
  int shifted_inliers = 0;
  for (const auto& [k1, k2] : graph.pairs[0].inliers)
    shifted_inliers +=
        k1 >= uint32_t(fooling.planar) && k1 < uint32_t(fooling.planar + fooling.shifted);
  EXPECT_LT(shifted_inliers, 0.05 * fooling.shifted);
  EXPECT_GT(graph.pairs[0].inliers.size() - shifted_inliers, 0.9 * correct_matches_12);
}

TEST(RelativePose, TooFewInliers) {
  TwoViews v = MakeTwoViews(4, false);
  v.geometry.inliers.resize(10);
  ImagePair pair;
  EXPECT_FALSE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
}

}  // namespace
}  // namespace handrig
