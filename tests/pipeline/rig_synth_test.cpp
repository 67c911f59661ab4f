// The rig and the export against real clients and the synthetic generator's
// ground truth:
//  - the bundled sample's GT mesh + joints -> skeleton -> skin -> hand.glb,
//  checked by the Khronos
//    glTF-Validator (scripts/validate_gltf.mjs) and by Blender
//    (scripts/blender_check.py);
//  - skin quality: the generator's hand posed by its own fist angles vs our
//  skinned rest hand
//    posed by the same bone rotations (mean vertex distance), and no
//    self-intersection at 45 deg;
//  - the time of skeleton + skin + export on a ~40 000-face mesh (printed, not
//  asserted).
#include <gtest/gtest.h>
#include <spdlog/fmt/fmt.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <set>

#include "handrig/core/files.h"
#include "handrig/core/subprocess.h"
#include "handrig/core/threads.h"
#include "handrig/geometry/marching_cubes.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/geometry/raycast.h"
#include "handrig/gltf/export.h"
#include "handrig/io/ply.h"
#include "handrig/rig/skeleton.h"
#include "handrig/rig/skin.h"
#include "handrig/synth/capture.h"
#include "handrig/synth/hand_model.h"
#include "pipeline/hand_scene.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

HandJoints3d JointsFromJson(const nlohmann::json &json) {
  HandJoints3d joints;
  joints.side = json.at("hand") == "left" ? Handedness::kLeft : Handedness::kRight;
  for (const nlohmann::json &j : json.at("joints")) {
    const int i = j.at("index").get<int>();
    for (int c = 0; c < 3; ++c) joints.position[i][c] = j["position"][c].get<double>();
    joints.confidence[i] = 1.0;
  }
  return joints;
}

// The generator's own joints (on the bone axes), fully confident.
HandJoints3d GeneratorJoints(const HandModel &hand) {
  HandJoints3d joints;
  joints.side = hand.side;
  for (int d = 0; d < kNumHandJoints; ++d) {
    joints.position[d] = hand.joints[d];
    joints.confidence[d] = 1;
  }
  return joints;
}

HandModel GeneratorHand(HandPose pose) {
  HandOptions o;
  o.voxel_mm = 1.0;
  o.pose = pose;
  return BuildHand(o);
}

TEST(RigExport, SampleGlbPassesTheKhronosValidatorAndBlender) {
  const fs::path gt = fs::path(HANDRIG_SOURCE_DIR) / "samples/hand24/gt";
  const TriangleMesh mesh = ReadPlyMesh(gt / "hand_mesh.ply");
  const HandJoints3d joints = JointsFromJson(ReadJson(gt / "joints.json"));
  const Skeleton skeleton = BuildRigSkeleton(joints, mesh, {});
  const SkinWeights weights = ComputeSkinWeights(mesh, skeleton, {});
  const GltfScene scene = MakeHandScene(skeleton, mesh, weights, {});
  const fs::path dir = fs::path(HANDRIG_BINARY_DIR) / "test_tmp" / "rig_export";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path glb = dir / "hand.glb";
  WriteFileAtomic(glb, WriteGlb(scene));
  const ObjFiles obj = WriteObj(scene, "hand.mtl", "hand_atlas.png");
  WriteFileAtomic(dir / "hand.obj", obj.obj);
  WriteFileAtomic(dir / "hand.mtl", obj.mtl);
  std::printf("wrote %s (%.1f MB)\n", glb.c_str(), fs::file_size(glb) / 1e6);

  const fs::path validator_log = dir / "validator.log";
  const fs::path script = fs::path(HANDRIG_SOURCE_DIR) / "scripts/validate_gltf.mjs";
  if (ProgramExists("node") &&
      fs::exists(fs::path(HANDRIG_SOURCE_DIR) / "models/node_modules/gltf-validator")) {
    const ProcessResult r = RunProcess({"node", script.string(), glb.string()}, validator_log, 30);
    std::printf("validator: %s\n", LastLines(validator_log, 1).c_str());
    EXPECT_EQ(r.exit_code, 0) << r.tail;
  } else {
    ADD_FAILURE() << "node or gltf-validator missing: run scripts/setup.sh";
  }
  if (ProgramExists("blender")) {
    const fs::path log = dir / "blender.log";
    const auto start = Clock::now();
    const ProcessResult r = RunProcess(
        {"blender", "-b", "--factory-startup", "--python-exit-code", "1", "--python",
         (fs::path(HANDRIG_SOURCE_DIR) / "scripts/blender_check.py").string(), "--", glb.string()},
        log, 40);
    std::printf("blender (%.1f s):\n%s\n", Seconds(start), LastLines(log, 16).c_str());
    EXPECT_EQ(r.exit_code, 0) << r.tail;
  } else {
    ADD_FAILURE() << "blender missing: run scripts/setup.sh";
  }
}

// The generator's own hand in the rest (spread) and the fist pose, in the same
// world placement.
struct PosedHands {
  HandModel rest, fist;
};

const PosedHands &Hands() {
  static const PosedHands hands = [] {
    PosedHands h;
    HandOptions o;
    o.voxel_mm = 1.0;
    o.pose = HandPose::kSpread;
    h.rest = BuildHand(o);
    o.pose = HandPose::kFist;
    h.fist = BuildHand(o);
    // BuildHand lifts each pose onto the table by its own lowest point: undo
    // the difference.
    const Eigen::Vector3f shift = (h.rest.offset - h.fist.offset).cast<float>();
    for (Eigen::Vector3f &v : h.fist.mesh.vertices) v += shift;
    for (Eigen::Vector3d &j : h.fist.joints) j += shift.cast<double>();
    return h;
  }();
  return hands;
}

// Bone frames of the generator: +y along parent(j) -> j, +z its dorsal
// direction.
Eigen::Matrix3d SynthBoneFrame(const HandModel &hand, int detected) {
  const int parent = detected % 4 == 1 ? 0 : detected - 1;
  const Eigen::Vector3d y = (hand.joints[detected] - hand.joints[parent]).normalized();
  Eigen::Vector3d z = hand.dorsal[detected] - hand.dorsal[detected].dot(y) * y;
  z.normalize();
  Eigen::Matrix3d f;
  f << y.cross(z), y, z;
  return f;
}

// Skinning transforms that give each rig bone the generator's rest -> fist
// rotation (identity for the wrist and finger metacarpals: the generator's palm
// does not move), chained from the wrist.
std::array<Eigen::Isometry3d, kNumRigJoints> GeneratorPoseSkinning(const Skeleton &s,
                                                                   const PosedHands &h) {
  std::array<Eigen::Matrix3d, kNumRigJoints> rotation;
  std::array<Eigen::Vector3d, kNumRigJoints> posed;
  std::array<Eigen::Isometry3d, kNumRigJoints> out;
  for (int j = 0; j < kNumRigJoints; ++j) {
    const int child = RigJointChild(j);
    rotation[j] = Eigen::Matrix3d::Identity();
    const bool finger_metacarpal = j >= 5 && (j - 5) % 5 == 0;
    if (child > 0 && j != kRigWrist && !finger_metacarpal) {
      int detected = -1;
      for (int d = 0; d < kNumHandJoints; ++d)
        if (RigJointFromDetected(d) == child) detected = d;
      rotation[j] = SynthBoneFrame(h.fist, detected) * SynthBoneFrame(h.rest, detected).transpose();
    }
    if (RigJointIsTip(j)) rotation[j] = rotation[RigJointParent(j)];
    const int parent = RigJointParent(j);
    posed[j] = parent < 0
                   ? s.position[j]
                   : Eigen::Vector3d(posed[parent] +
                                     rotation[parent] * (s.position[j] - s.position[parent]));
    out[j].setIdentity();
    out[j].linear() = rotation[j];
    out[j].translation() = posed[j] - rotation[j] * s.position[j];
  }
  return out;
}

TEST(RigSynth, SkinnedFistMatchesTheGeneratorsFist) {
  const PosedHands &h = Hands();
  const HandJoints3d joints = GeneratorJoints(h.rest);
  const Skeleton s = BuildRigSkeleton(joints, h.rest.mesh, {});
  const SkinWeights w = ComputeSkinWeights(h.rest.mesh, s, {});
  const std::vector<Eigen::Vector3f> skinned =
      SkinVertices(h.rest.mesh.vertices, w, GeneratorPoseSkinning(s, h));
  const MeshDistance to_gt(h.fist.mesh.vertices, h.fist.mesh.faces);
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3f &v : skinned) points.push_back(v.cast<double>());
  const std::vector<double> d = to_gt.Distances(points);
  double mean = 0, worst = 0;
  for (double x : d) mean += x / d.size(), worst = std::max(worst, x);
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  // The reverse direction: generator's fist -> our skinned surface.
  const MeshDistance to_ours(skinned, h.rest.mesh.faces);
  std::vector<Eigen::Vector3d> gt_points;
  for (const Eigen::Vector3f &v : h.fist.mesh.vertices) gt_points.push_back(v.cast<double>());
  double back = 0;
  for (double x : to_ours.Distances(gt_points)) back += x / gt_points.size();
  std::printf(
      "fist: skinned -> generator mean %.2f mm, median %.2f, 95th "
      "%.2f, max %.2f; "
      "generator -> skinned mean %.2f mm\n",
      1e3 * mean, 1e3 * sorted[sorted.size() / 2], 1e3 * sorted[sorted.size() * 95 / 100],
      1e3 * worst, 1e3 * back);
  EXPECT_LT(mean, 0.003);
}

// Edges of the mesh that pierce a triangle they do not belong to (their first
// vertices in `where`, when given). With `rest`, only piercings where some vertex
// moved from it count: the generator's flat wrist cut has near-coincident faces
// whose ray tests flip with float rounding alone (one static wrist edge otherwise
// counts as a fold of the index and of the ring finger).
int SelfIntersections(const std::vector<Eigen::Vector3f> &v, const std::vector<Eigen::Vector3i> &f,
                      std::vector<int> *where = nullptr,
                      const std::vector<Eigen::Vector3f> *rest = nullptr) {
  auto moved = [&](int i) { return !rest || (v[i] - (*rest)[i]).norm() > 1e-6f; };
  const RayCaster caster(v, f);
  std::set<std::pair<int, int>> edges;
  for (const Eigen::Vector3i &t : f)
    for (int k = 0; k < 3; ++k) edges.insert(std::minmax(t[k], t[(k + 1) % 3]));
  int count = 0;
  for (const auto &[a, b] : edges) {
    Ray ray;
    ray.origin = v[a];
    ray.direction = v[b] - v[a];
    ray.t_near = 1e-4f;
    ray.t_far = 1 - 1e-4f;
    for (int guard = 0; guard < 8; ++guard) {
      const RayHit hit = caster.Intersect(ray);
      if (!hit.hit()) break;
      const Eigen::Vector3i &t = f[hit.triangle];
      if ((t.array() != a).all() && (t.array() != b).all()) {
        if (!(moved(a) || moved(b) || moved(t[0]) || moved(t[1]) || moved(t[2]))) break;
        ++count;
        if (where) where->insert(where->end(), {a, t[0]});
        break;
      }
      ray.t_near = hit.distance + 1e-4f;
    }
  }
  return count;
}

// Each finger flexed 45 degrees at all three joints: the skin must not fold
// into itself (the LBS collapse at a joint's crease). Edges of one finger
// piercing a neighbour's surface are contacts, not folds: the generator's
// fingers touch at their bases, so they are counted apart. (Before the skin's
// weight smoothing: 0 / 59 / 113 / 161 / 80 folding edges for thumb..pinky at the
// MCP creases and webs; the pinky also flexed into the ring finger.)
TEST(RigSynth, NoSelfIntersectionAtFortyFiveDegreesOfFlexion) {
  const PosedHands &h = Hands();
  const HandJoints3d joints = GeneratorJoints(h.rest);
  const Skeleton s = BuildRigSkeleton(joints, h.rest.mesh, {});
  const SkinWeights w = ComputeSkinWeights(h.rest.mesh, s, {});
  auto digit_of = [&](int v) { return RigJointDigit(w.joints[v][0]); };
  EXPECT_EQ(SelfIntersections(h.rest.mesh.vertices, h.rest.mesh.faces), 0);
  for (int digit = 0; digit < kNumRigDigits; ++digit) {
    auto pose = PoseRotations(s, RigPose::kRest);
    for (int k = 1; k <= (digit == 0 ? 2 : 3); ++k)
      pose[RigDigitJoint(digit, k)] = Eigen::AngleAxisd(-M_PI / 4, Eigen::Vector3d::UnitX());
    const auto posed = SkinVertices(h.rest.mesh.vertices, w, SkinningTransforms(s, pose));
    std::vector<int> where;
    SelfIntersections(posed, h.rest.mesh.faces, &where, &h.rest.mesh.vertices);
    int folds = 0, contacts = 0;
    for (size_t i = 0; i + 1 < where.size(); i += 2) {
      const int a = digit_of(where[i]), b = digit_of(where[i + 1]);
      (a >= 0 && b >= 0 && a != b ? contacts : folds)++;
    }
    std::printf(
        "digit %d flexed 45 degrees at every joint: %d folds, %d "
        "contacts with a neighbour\n",
        digit, folds, contacts);
    EXPECT_EQ(folds, 0) << digit;
  }
}

// A left hand (the generator's mirror image): right-handed frames, +z still
// dorsal, thumb toward -X in the glTF frame, flexion still toward the palm,
// weights still valid.
// The generator's own hand, curled and in a fist: its joints lie on the bone axes, so the
// skeleton stage must leave them where they are (the spread hand's version of this is in
// tests/rig). A curled finger's phalanges point down and back toward the palm, so "the back of
// the finger" turns with each phalanx, and the tips end next to the palm.
TEST(RigSynth, KeepsCurledGroundTruthJointsInPlace) {
  for (const HandPose pose : {HandPose::kCurl, HandPose::kFist}) {
    const HandModel hand = GeneratorHand(pose);
    const Skeleton s = BuildRigSkeleton(GeneratorJoints(hand), hand.mesh, {});
    double mean = 0, worst = 0;
    std::string per_joint;
    for (int d = 0; d < kNumHandJoints; ++d) {
      const double e = (s.position[RigJointFromDetected(d)] - hand.joints[d]).norm();
      mean += e / kNumHandJoints;
      worst = std::max(worst, e);
      per_joint += fmt::format(" {:.1f}", 1e3 * e);
    }
    std::printf("%s: MPJPE %.2f mm, max %.2f mm; per joint:%s\n", std::string(EnumToString(pose)).c_str(), 1e3 * mean,
                1e3 * worst, per_joint.c_str());
    for (const std::string &w : s.warnings) std::printf("  warning: %s\n", w.c_str());
    EXPECT_LT(mean, 0.002) << EnumToString(pose);
    EXPECT_LT(worst, 0.005) << EnumToString(pose);
    // The user is told why a curled capture rigs less well and what to do, in the log and in the
    // glb.
    const auto curled = [](const std::string &w) {
      return w.rfind("curled fingers (index", 0) == 0 && w.find("pinky") != std::string::npos &&
             w.find("photograph the hand open and flat") != std::string::npos;
    };
    EXPECT_TRUE(std::any_of(s.warnings.begin(), s.warnings.end(), curled)) << EnumToString(pose);
    const GltfScene scene = MakeHandScene(s, hand.mesh, ComputeSkinWeights(hand.mesh, s, {}), {});
    const auto glb_warnings = scene.extras.at("rig_warnings").get<std::vector<std::string>>();
    EXPECT_EQ(glb_warnings, s.warnings) << EnumToString(pose);
  }
}

// Fingers that touch are one solid in a reconstructed mesh (flat25L: a chord across any PIP or
// DIP spans its neighbours). The generator's flat hand has its fingers side by side and fused
// like that; each joint is detected 4 mm toward the back of its finger (where keypoints3d lands on
// the visible skin) and 2.5 mm toward the little finger. The finger joints go back under the
// ridge of the finger's back, half the neighbours' spacing below it. The generator's neighbouring
// fingers overlap a little (their spacing is up to 4 mm less than their widths), so the centres
// stay 1-2 mm dorsal of the axes.
TEST(RigSynth, TouchingFingersAreCentredUnderTheirRidges) {
  constexpr double kDorsalOffsetM = 0.004, kLateralOffsetM = 0.0025;
  const HandSkeleton skeleton = BuildSkeleton(HandPose::kFlat);
  const HandSurface surface(skeleton);
  TriangleMesh mesh = MarchingCubes([&](const Eigen::Vector3d &p) { return surface.Distance(p); },
                                    surface.Bounds(), 1.0);
  for (Eigen::Vector3f &v : mesh.vertices) v *= 1e-3f;
  HandJoints3d detected;
  detected.side = Handedness::kRight;
  for (int d = 0; d < kNumHandJoints; ++d) {
    detected.position[d] = 1e-3 * skeleton.joints[d] + kDorsalOffsetM * skeleton.dorsal[d] +
                           kLateralOffsetM * Eigen::Vector3d::UnitX();
    detected.confidence[d] = 1;
  }
  const Skeleton s = BuildRigSkeleton(detected, mesh, {});
  double dorsal_error = 0;  // mean over the 8 finger PIPs and DIPs
  for (int digit = 1; digit < kNumRigDigits; ++digit)
    for (int k = 1; k <= 2; ++k) {  // PIP, DIP
      const int d = 1 + 4 * digit + k, r = RigJointFromDetected(d);
      const Eigen::Vector3d error = s.position[r] - 1e-3 * skeleton.joints[d];
      std::printf("%s: %s, %.2f mm from the joint (%.2f dorsal, %.2f lateral)\n", RigJointName(r),
                  std::string(EnumToString(s.source[r])).c_str(), 1e3 * error.norm(),
                  1e3 * error.dot(skeleton.dorsal[d]), 1e3 * error.x());
      EXPECT_EQ(s.source[r], RigJointSource::kCentred) << RigJointName(r);
      EXPECT_LT(std::abs(error.x()), 0.001) << RigJointName(r);
      EXPECT_LT(std::abs(error.dot(skeleton.dorsal[d])), 0.003) << RigJointName(r);
      dorsal_error += std::abs(error.dot(skeleton.dorsal[d])) / 8;
    }
  EXPECT_LT(dorsal_error, 0.0015);
  for (const std::string &w : s.warnings) std::printf("  warning: %s\n", w.c_str());
}

// The curl pose's flexion as the skeleton measures it, against the spread pose's (the
// generator's angles at every finger's MCP / PIP / DIP: curl 45 / 55 / 40, spread 3 / 5 / 3
// degrees; the difference, because the rig's metacarpal runs from the wrist line and the
// generator's along its palm), and the demo fist from the curl: the fist's angles in all.
TEST(RigSynth, CurledHandsFlexionAndItsFist) {
  auto skeleton = [](HandPose pose) {
    const HandModel hand = GeneratorHand(pose);
    return BuildRigSkeleton(GeneratorJoints(hand), hand.mesh, {});
  };
  const Skeleton curl = skeleton(HandPose::kCurl), spread = skeleton(HandPose::kSpread);
  const auto fist = PoseRotations(curl, RigPose::kFist);
  const double generator_bend[3] = {45 - 3, 55 - 5, 40 - 3}, fist_deg[3] = {85, 100, 55};
  for (int digit = 1; digit < kNumRigDigits; ++digit)
    for (int k = 1; k <= 3; ++k) {
      const int j = RigDigitJoint(digit, k);
      const double rest = RestFlexionDeg(curl, j), bend = rest - RestFlexionDeg(spread, j);
      const double added = 2 * std::acos(std::min(1.0, std::abs(fist[j].w()))) * 180 / M_PI;
      std::printf("%s: curl flexion %.1f deg (%.1f more than spread), fist adds %.1f\n",
                  RigJointName(j), rest, bend, added);
      EXPECT_NEAR(bend, generator_bend[k - 1], 3) << RigJointName(j);
      EXPECT_NEAR(rest + added, fist_deg[k - 1], 0.5) << RigJointName(j);
    }
}

TEST(RigSynth, LeftHand) {
  HandOptions o;
  o.side = Handedness::kLeft;
  o.voxel_mm = 1.5;
  const HandModel hand = BuildHand(o);
  const HandJoints3d joints = GeneratorJoints(hand);
  ASSERT_EQ(joints.side, Handedness::kLeft);
  SkeletonSummary summary;
  const Skeleton s = BuildRigSkeleton(joints, hand.mesh, {}, &summary);
  double mpjpe = 0;
  for (int d = 0; d < kNumHandJoints; ++d)
    mpjpe += (s.position[RigJointFromDetected(d)] - hand.joints[d]).norm() / kNumHandJoints;
  std::printf("left hand: MPJPE %.2f mm, %zu warnings\n", 1e3 * mpjpe, s.warnings.size());
  EXPECT_LT(mpjpe, 0.002);
  for (int j = 0; j < kNumRigJoints; ++j) {
    EXPECT_NEAR(s.rotation[j].determinant(), 1, 1e-9);
    EXPECT_GT(s.rotation[j].col(2).z(), 0.1) << RigJointName(j);
  }
  const Skeleton g = TransformSkeleton(s, ComputeHandFrame(s, ScaleSource::kMetric, 0.185));
  EXPECT_LT(g.position[RigDigitJoint(0, 3)].x(), -0.03);
  auto pose = PoseRotations(s, RigPose::kIndexFlex45);
  const auto posed = PosedJointTransforms(s, pose);
  EXPECT_LT(posed[RigDigitJoint(1, 4)].translation().z(),
            s.position[RigDigitJoint(1, 4)].z() - 0.02);
  const SkinWeights w = ComputeSkinWeights(hand.mesh, s, {});
  for (size_t v = 0; v < w.size(); ++v)
    ASSERT_NEAR(w.weights[v][0] + w.weights[v][1] + w.weights[v][2] + w.weights[v][3], 1, 1e-6);
}

TEST(RigSynth, SpeedOfSkeletonSkinAndExportOnAFortyThousandFaceMesh) {
  HandOptions o;
  o.voxel_mm = 1.85;  // ~40 000 faces
  const HandModel hand = BuildHand(o);
  const HandJoints3d joints = GeneratorJoints(hand);
  const auto t0 = Clock::now();
  const Skeleton s = BuildRigSkeleton(joints, hand.mesh, {});
  const double t_skeleton = Seconds(t0);
  const auto t1 = Clock::now();
  SkinSummary summary;
  const SkinWeights w = ComputeSkinWeights(hand.mesh, s, {}, &summary);
  const double t_skin = Seconds(t1);
  const auto t2 = Clock::now();
  const GltfScene scene = MakeHandScene(s, hand.mesh, w, {});
  const std::string glb = WriteGlb(scene);
  const ObjFiles obj = WriteObj(scene, "a", "b");
  const double t_export = Seconds(t2);
  std::printf(
      "%zu faces, %zu vertices: skeleton %.2f s, skin %.2f s (visibility %.2f, "
      "Laplacian + LDLT + solves %.2f), export glb+obj %.2f s; total %.2f s on "
      "%d threads\n",
      hand.mesh.faces.size(), hand.mesh.vertices.size(), t_skeleton, t_skin,
      summary.visibility_seconds, summary.solve_seconds, t_export, t_skeleton + t_skin + t_export,
      NumThreads());
  EXPECT_GT(glb.size(), 0u);
}

}  // namespace
}  // namespace handrig
