#include "handrig/rig/skin.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>

#include "rig_test_data.h"

namespace handrig {
namespace {

using testing::SampleJoints;
using testing::SampleMesh;

TEST(CotangentLaplacian, UnitSquareHasTheHandComputedWeights) {
  // Two right isosceles triangles: every edge weight is (cot 45 + cot 90) / 2 or cot 45 / 2.
  const std::vector<Eigen::Vector3f> v = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const Eigen::SparseMatrix<double> l = CotangentLaplacian(v, {{0, 1, 2}, {0, 2, 3}});
  const Eigen::MatrixXd d(l);
  Eigen::Matrix4d expected;
  expected << 1, -0.5, 0, -0.5,  //
      -0.5, 1, -0.5, 0,          //
      0, -0.5, 1, -0.5,          //
      -0.5, 0, -0.5, 1;
  EXPECT_LT((d - expected).norm(), 1e-12) << d;
  const Eigen::VectorXd area = VertexAreas(v, {{0, 1, 2}, {0, 2, 3}});
  EXPECT_NEAR(area[0], 1.0 / 3, 1e-12);  // two triangles of area 1/2, a third each
  EXPECT_NEAR(area[1], 1.0 / 6, 1e-12);
}

// Icosahedron subdivided `levels` times, projected onto the unit sphere.
void UnitSphere(int levels, std::vector<Eigen::Vector3f>* v, std::vector<Eigen::Vector3i>* f) {
  const float t = (1 + std::sqrt(5.0f)) / 2;
  *v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
        {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  *f = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
        {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
        {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& p : *v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v->push_back(((*v)[a] + (*v)[b]).normalized());
      return mid[key] = static_cast<int>(v->size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : *f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      next.insert(next.end(), {{tri[0], a, c}, {tri[1], b, a}, {tri[2], c, b}, {a, b, c}});
    }
    *f = next;
  }
}

TEST(CotangentLaplacian, MeanCurvatureOfTheUnitSphereAndLinearPrecision) {
  std::vector<Eigen::Vector3f> v;
  std::vector<Eigen::Vector3i> f;
  UnitSphere(4, &v, &f);
  const Eigen::SparseMatrix<double> l = CotangentLaplacian(v, f);
  const Eigen::VectorXd area = VertexAreas(v, f);
  EXPECT_NEAR(area.sum(), 4 * M_PI, 0.02);
  Eigen::MatrixXd x(v.size(), 3);
  for (size_t i = 0; i < v.size(); ++i) x.row(i) = v[i].cast<double>().transpose();
  // -Delta x = 2 H n with H = 1 on the unit sphere: (L x)_i / A_i = 2 x_i.
  const Eigen::MatrixXd lx = l * x;
  double worst = 0;
  for (size_t i = 0; i < v.size(); ++i)
    worst = std::max(worst, (lx.row(i).transpose() / area[i] - 2 * x.row(i).transpose()).norm());
  // Pointwise, lumped areas are only approximate on the irregular icosphere; in integral,
  // trace(X^T L X) = sum over coordinates of the Dirichlet energy = 2 x area = 8 pi.
  EXPECT_LT(worst, 0.35);
  EXPECT_NEAR((x.transpose() * lx).trace(), 8 * M_PI, 0.01 * 8 * M_PI);
  // Rows sum to zero (constants are harmonic), and L is symmetric.
  EXPECT_LT((l * Eigen::VectorXd::Ones(v.size())).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((Eigen::SparseMatrix<double>(l.transpose()) - l).norm(), 1e-12);
}

struct SampleRig {
  Skeleton skeleton;
  SkinWeights weights;
  SkinSummary summary;
};

const SampleRig& Rig() {
  static const SampleRig rig = [] {
    SampleRig r;
    r.skeleton = BuildRigSkeleton(SampleJoints(), SampleMesh(), {});
    r.weights = ComputeSkinWeights(SampleMesh(), r.skeleton, {}, &r.summary);
    return r;
  }();
  return rig;
}

TEST(SkinWeights, PartitionOfUnityAndNoVertexUnweighted) {
  const SampleRig& rig = Rig();
  std::printf(
      "skin: %zu vertices, %d bones, %.2f influences per vertex, %zu hidden, %zu fallback, "
      "%.2f s (visibility %.2f s, solve %.2f s)\n",
      rig.summary.num_vertices, rig.summary.num_bones, rig.summary.mean_influences,
      rig.summary.hidden_vertices, rig.summary.fallback_vertices, rig.summary.seconds,
      rig.summary.visibility_seconds, rig.summary.solve_seconds);
  ASSERT_EQ(rig.weights.size(), SampleMesh().vertices.size());
  EXPECT_EQ(rig.summary.num_bones, 20);
  for (size_t v = 0; v < rig.weights.size(); ++v) {
    double sum = 0;
    for (int i = 0; i < kMaxInfluences; ++i) {
      const float w = rig.weights.weights[v][i];
      EXPECT_GE(w, 0);
      if (i > 0) {
        EXPECT_LE(w, rig.weights.weights[v][i - 1]);
      }
      if (w > 0) {
        EXPECT_FALSE(RigJointIsTip(rig.weights.joints[v][i]));
      }
      sum += w;
    }
    ASSERT_NEAR(sum, 1, 1e-6) << v;
    ASSERT_GT(rig.weights.weights[v][0], 0) << v;
  }
  EXPECT_LT(rig.summary.fallback_vertices, rig.weights.size() / 1000);
}

TEST(SkinWeights, FingertipsFollowTheirFingerAndNoFingerDrivesItsNeighbour) {
  const SampleRig& rig = Rig();
  const Skeleton& s = rig.skeleton;
  const auto& mesh = SampleMesh();
  int index_tip_vertices = 0, web_shared = 0;
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Eigen::Vector3d p = mesh.vertices[v].cast<double>();
    const int dominant = rig.weights.joints[v][0];
    // Near the index fingertip: the index distal bone dominates.
    if ((p - s.position[RigDigitJoint(1, 4)]).norm() < 0.006) {
      ++index_tip_vertices;
      EXPECT_EQ(dominant, RigDigitJoint(1, 3)) << v;
    }
    // A vertex dominated by a bone of one digit has no weight from another digit's phalanges,
    // except at the web between two fingers: a vertex dominated by a finger's proximal phalanx
    // or metacarpal may take some of the neighbouring finger's proximal phalanx. The thumb
    // never shares its phalanges; the wrist's vertices take none.
    const int digit = RigJointDigit(dominant);
    const bool web_side =
        digit >= 1 && (dominant == RigDigitJoint(digit, 0) || dominant == RigDigitJoint(digit, 1));
    for (int i = 0; i < kMaxInfluences; ++i) {
      const int joint = rig.weights.joints[v][i];
      const int other = RigJointDigit(joint);
      if (!(rig.weights.weights[v][i] > 0) || other < 0 || other == digit ||
          joint == RigDigitJoint(other, 0))
        continue;
      const bool web_share = web_side && other >= 1 && std::abs(other - digit) == 1 &&
                             joint == RigDigitJoint(other, 1);
      EXPECT_TRUE(web_share) << v << ": " << RigJointName(dominant) << " dominates, weight "
                             << rig.weights.weights[v][i] << " on " << RigJointName(joint);
      ++web_shared;
    }
  }
  std::printf("%d influences shared across a web\n", web_shared);
  EXPECT_GT(index_tip_vertices, 20);
}

TEST(SkinWeights, RestPoseSkinningIsTheIdentity) {
  const SampleRig& rig = Rig();
  const auto skinning =
      SkinningTransforms(rig.skeleton, PoseRotations(rig.skeleton, RigPose::kRest));
  const auto out = SkinVertices(SampleMesh().vertices, rig.weights, skinning);
  double worst = 0;
  for (size_t v = 0; v < out.size(); ++v)
    worst = std::max(worst, double((out[v] - SampleMesh().vertices[v]).norm()));
  EXPECT_LT(worst, 1e-6);
}

TEST(SkinWeights, BinaryRoundTripAndCorruptFiles) {
  const SampleRig& rig = Rig();
  const std::string bytes = SerializeSkinWeights(rig.weights);
  EXPECT_EQ(bytes.size(), 20 + 20 * rig.weights.size());
  EXPECT_EQ(bytes.substr(0, 4), "HRSW");
  const SkinWeights back = ParseSkinWeights(bytes);
  EXPECT_EQ(back.joints, rig.weights.joints);
  EXPECT_EQ(back.weights, rig.weights.weights);
  EXPECT_THROW(ParseSkinWeights(bytes.substr(0, bytes.size() - 1)), Error);
  std::string bad = bytes;
  bad[20] = 30;  // joint 30 does not exist
  EXPECT_THROW(ParseSkinWeights(bad), Error);
}

}  // namespace
}  // namespace handrig
