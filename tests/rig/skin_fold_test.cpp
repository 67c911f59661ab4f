// Linear blend skinning with our weights must not fold the skin into itself when a finger bends:
// the bundled sample's hand (the generator's spread pose) flexed 45 degrees at each phalanx
// joint of one digit alone, and at all of them at once.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <set>

#include "handrig/geometry/raycast.h"
#include "handrig/rig/skin.h"
#include "rig_test_data.h"

namespace handrig {
namespace {

using testing::SampleJoints;
using testing::SampleMesh;

struct Piercing {
  int a, b;           // the edge
  Eigen::Vector3i t;  // the triangle it pierces
};

// Edges of the posed mesh that pierce a triangle they do not belong to. Only pairs where some
// vertex moved count: a fold the pose made (the generator's flat forearm cut has near-coincident
// faces whose ray tests flip with float rounding alone). An edge with an end within 10 um of the
// triangle's plane touches it rather than folds through it: the compressed skin of a flexed
// crease meets itself there, and whether such an edge counts flipped with joint moves of 1 um.
bool Touches(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& t0,
             const Eigen::Vector3f& t1, const Eigen::Vector3f& t2) {
  constexpr float kContactMetres = 1e-5f;
  const Eigen::Vector3f n = (t1 - t0).cross(t2 - t0).normalized();
  return std::min(std::abs(n.dot(a - t0)), std::abs(n.dot(b - t0))) < kContactMetres;
}

std::vector<Piercing> PiercingEdges(const std::vector<Eigen::Vector3f>& rest,
                                    const std::vector<Eigen::Vector3f>& v,
                                    const std::vector<Eigen::Vector3i>& f) {
  const RayCaster caster(v, f);
  std::set<std::pair<int, int>> edges;
  for (const Eigen::Vector3i& t : f)
    for (int k = 0; k < 3; ++k) edges.insert(std::minmax(t[k], t[(k + 1) % 3]));
  auto moved = [&](int i) { return (v[i] - rest[i]).norm() > 1e-6f; };
  std::vector<Piercing> out;
  for (const auto& [a, b] : edges) {
    Ray ray;
    ray.origin = v[a];
    ray.direction = v[b] - v[a];
    ray.t_near = 1e-4f;
    ray.t_far = 1 - 1e-4f;
    for (int guard = 0; guard < 8; ++guard) {
      const RayHit hit = caster.Intersect(ray);
      if (!hit.hit()) break;
      const Eigen::Vector3i& t = f[hit.triangle];
      if ((t.array() != a).all() && (t.array() != b).all()) {
        if ((moved(a) || moved(b) || moved(t[0]) || moved(t[1]) || moved(t[2])) &&
            !Touches(v[a], v[b], v[t[0]], v[t[1]], v[t[2]]))
          out.push_back({a, b, t});
        break;
      }
      ray.t_near = hit.distance + 1e-4f;
    }
  }
  return out;
}

struct FoldCount {
  int folds = 0;         // the skin of one digit (or of the palm) piercing itself
  int contacts = 0;      // the skins of two digits meeting (the fingers touch at their bases)
  int legacy_folds = 0;  // tests/pipeline's rule: the edge's first vertex and the triangle's first
};

FoldCount CountFolds(const Skeleton& s, const SkinWeights& w,
                     const std::array<Eigen::Quaterniond, kNumRigJoints>& pose) {
  const TriangleMesh& mesh = SampleMesh();
  const auto posed = SkinVertices(mesh.vertices, w, SkinningTransforms(s, pose));
  auto digit_of = [&](int v) { return RigJointDigit(w.joints[v][0]); };
  FoldCount count;
  for (const Piercing& p : PiercingEdges(mesh.vertices, posed, mesh.faces)) {
    std::set<int> digits;
    for (int v : {p.a, p.b, p.t[0], p.t[1], p.t[2]})
      if (digit_of(v) >= 0) digits.insert(digit_of(v));
    (digits.size() > 1 ? count.contacts : count.folds)++;
    const int da = digit_of(p.a), dt = digit_of(p.t[0]);
    if (!(da >= 0 && dt >= 0 && da != dt)) ++count.legacy_folds;
  }
  return count;
}

struct SampleRig {
  Skeleton skeleton;
  SkinWeights weights;
};

const SampleRig& Rig() {
  static const SampleRig rig = [] {
    SampleRig r;
    r.skeleton = BuildRigSkeleton(SampleJoints(), SampleMesh(), {});
    r.weights = ComputeSkinWeights(SampleMesh(), r.skeleton, {});
    return r;
  }();
  return rig;
}

TEST(SkinFolds, RestMeshIsFreeOfSelfIntersections) {
  const auto& v = SampleMesh().vertices;
  std::vector<Eigen::Vector3f> shifted = v;
  for (auto& p : shifted) p.x() += 1.0f;  // every vertex "moved": all piercings count
  EXPECT_TRUE(PiercingEdges(v, shifted, SampleMesh().faces).empty());
}

TEST(SkinFolds, NoFoldAtFortyFiveDegreesOfFlexion) {
  const SampleRig& rig = Rig();
  const auto flexed = Eigen::AngleAxisd(-M_PI / 4, Eigen::Vector3d::UnitX());
  for (int digit = 0; digit < kNumRigDigits; ++digit) {
    const int last = digit == 0 ? 2 : 3;  // phalanx joints: thumb 1..2, fingers 1..3
    // Each joint alone, then all of the digit's joints at once.
    for (int only = 1; only <= last + 1; ++only) {
      auto pose = PoseRotations(rig.skeleton, RigPose::kRest);
      for (int k = 1; k <= last; ++k)
        if (only == last + 1 || k == only) pose[RigDigitJoint(digit, k)] = flexed;
      const FoldCount c = CountFolds(rig.skeleton, rig.weights, pose);
      const std::string what =
          only == last + 1 ? "every joint" : RigJointName(RigDigitJoint(digit, only));
      std::printf(
          "digit %d, %s flexed 45 deg: %d folds, %d contacts between digits (%d folds "
          "by the edge's and the triangle's first vertex)\n",
          digit, what.c_str(), c.folds, c.contacts, c.legacy_folds);
      EXPECT_EQ(c.folds, 0) << what;
    }
  }
}

}  // namespace
}  // namespace handrig
