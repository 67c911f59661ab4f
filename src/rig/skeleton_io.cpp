// rig/skeleton.json, the hand frame, poses and forward kinematics.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "handrig/core/error.h"
#include "handrig/rig/skeleton.h"

namespace handrig {

namespace {

constexpr double kDegree = std::numbers::pi / 180;

nlohmann::json VectorJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Vector3d VectorFromJson(const nlohmann::json& j) {
  if (!j.is_array() || j.size() != 3) throw Error("skeleton.json: a 3-vector is malformed");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

}  // namespace

nlohmann::json SkeletonToJson(const Skeleton& s) {
  std::array<int, kNumRigJoints> mediapipe_index;
  mediapipe_index.fill(-1);
  for (int d = 0; d < kNumHandJoints; ++d) mediapipe_index[RigJointFromDetected(d)] = d;
  nlohmann::json joints = nlohmann::json::array();
  for (int j = 0; j < kNumRigJoints; ++j) {
    nlohmann::json rotation = nlohmann::json::array();
    for (int r = 0; r < 3; ++r) rotation.push_back(VectorJson(s.rotation[j].row(r).transpose()));
    joints.push_back({{"index", j},
                      {"name", RigJointName(j)},
                      {"mediapipe_index", mediapipe_index[j]},  // -1: a metacarpal joint
                      {"parent", RigJointParent(j)},
                      {"position", VectorJson(s.position[j])},
                      {"rotation", rotation},
                      {"confidence", s.confidence[j]},
                      {"source", EnumToString(s.source[j])},
                      {"limits",
                       {{"flexion_deg", s.limits[j].flexion},
                        {"extension_deg", s.limits[j].extension},
                        {"abduction_deg", s.limits[j].abduction}}}});
  }
  return {{"format", "handrig-skeleton"},
          {"version", 1},
          {"frame",
           "mesh frame and units; rotation = world from joint (columns x, y, z): +y along "
           "the bone to the child, +z toward the back of the hand, flexion about -x"},
          {"side", EnumToString(s.side)},
          {"hand_length", s.hand_length},
          {"joints", joints},
          {"warnings", s.warnings}};
}

Skeleton SkeletonFromJson(const nlohmann::json& json) {
  try {
    if (json.value("format", "") != "handrig-skeleton" || json.value("version", 0) != 1)
      throw Error("skeleton.json: not a handrig skeleton (version 1)");
    Skeleton s;
    if (!EnumFromString(json.at("side").get<std::string>(), &s.side))
      throw Error("skeleton.json: bad side");
    s.hand_length = json.at("hand_length").get<double>();
    const nlohmann::json& joints = json.at("joints");
    if (!joints.is_array() || joints.size() != kNumRigJoints)
      throw Error("skeleton.json: expected 25 joints");
    for (int j = 0; j < kNumRigJoints; ++j) {
      const nlohmann::json& jj = joints[j];
      if (jj.at("name").get<std::string>() != RigJointName(j))
        throw Error("skeleton.json: joint " + std::to_string(j) + " is not " + RigJointName(j));
      s.position[j] = VectorFromJson(jj.at("position"));
      for (int r = 0; r < 3; ++r) s.rotation[j].row(r) = VectorFromJson(jj.at("rotation").at(r));
      s.confidence[j] = jj.at("confidence").get<double>();
      if (!EnumFromString(jj.at("source").get<std::string>(), &s.source[j]))
        throw Error("skeleton.json: bad joint source");
      const nlohmann::json& l = jj.at("limits");
      s.limits[j] = {l.at("flexion_deg").get<double>(), l.at("extension_deg").get<double>(),
                     l.at("abduction_deg").get<double>()};
    }
    s.warnings = json.at("warnings").get<std::vector<std::string>>();
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw Error("skeleton.json is malformed", e.what(), "re-run the skeleton stage");
  }
}

HandFrame ComputeHandFrame(const Skeleton& s, ScaleSource source, double nominal_hand_length_m) {
  HR_CHECK(s.hand_length > 0, "skeleton without a hand length");
  HandFrame f;
  f.origin = s.position[kRigWrist];
  // Rows: glTF axes in world coordinates. The wrist frame is (x, y, z = dorsal); glTF has the
  // palm toward +Z, so X = -x, Y = y, Z = -z.
  const Eigen::Matrix3d& w = s.rotation[kRigWrist];
  f.rotation.row(0) = -w.col(0).transpose();
  f.rotation.row(1) = w.col(1).transpose();
  f.rotation.row(2) = -w.col(2).transpose();
  f.scale = source == ScaleSource::kMetric ? 1.0 : nominal_hand_length_m / s.hand_length;
  return f;
}

Skeleton TransformSkeleton(const Skeleton& skeleton, const HandFrame& frame) {
  Skeleton s = skeleton;
  for (int j = 0; j < kNumRigJoints; ++j) {
    s.position[j] = frame.Apply(skeleton.position[j]);
    s.rotation[j] = frame.rotation * skeleton.rotation[j];
  }
  s.hand_length *= frame.scale;
  return s;
}

TriangleMesh TransformMesh(const TriangleMesh& mesh, const HandFrame& frame) {
  TriangleMesh out = mesh;
  for (Eigen::Vector3f& v : out.vertices) v = frame.Apply(v.cast<double>()).cast<float>();
  const Eigen::Matrix3f r = frame.rotation.cast<float>();
  for (Eigen::Vector3f& n : out.normals) n = r * n;
  return out;
}

double RestFlexionDeg(const Skeleton& s, int joint) {
  const int parent = RigJointParent(joint);
  if (parent < 0) return 0;
  // The joint's +y in its parent's frame; flexion by theta about -x turns +y into
  // (0, cos theta, -sin theta).
  const Eigen::Vector3d y = s.rotation[parent].transpose() * s.rotation[joint].col(1);
  return std::atan2(-y.z(), y.y()) / kDegree;
}

std::array<Eigen::Quaterniond, kNumRigJoints> PoseRotations(const Skeleton& s, RigPose pose) {
  std::array<Eigen::Quaterniond, kNumRigJoints> q;
  q.fill(Eigen::Quaterniond::Identity());
  auto flex = [](double deg) {
    return Eigen::Quaterniond(Eigen::AngleAxisd(-deg * kDegree, Eigen::Vector3d::UnitX()));
  };
  // +angle about z turns +y toward -x: toward the thumb for a right hand (x points ulnar).
  const double radial = s.side == Handedness::kRight ? 1.0 : -1.0;
  auto abduct = [&](double radial_deg) {
    return Eigen::Quaterniond(
        Eigen::AngleAxisd(radial * radial_deg * kDegree, Eigen::Vector3d::UnitZ()));
  };
  switch (pose) {
    case RigPose::kRest:
      break;
    case RigPose::kFist: {
      // The fist's flexion of each joint from a straight digit; a hand captured already bent
      // (curled) flexes only the rest of the way, or its fingers would pass through the palm.
      auto to_fist = [&](int joint, double fist_deg) {
        q[joint] = flex(std::max(0.0, fist_deg - RestFlexionDeg(s, joint)));
      };
      to_fist(RigDigitJoint(0, 0), 25);
      to_fist(RigDigitJoint(0, 1), 40);
      to_fist(RigDigitJoint(0, 2), 45);
      for (int digit = 1; digit < kNumRigDigits; ++digit) {
        to_fist(RigDigitJoint(digit, 1), 85);
        to_fist(RigDigitJoint(digit, 2), 100);
        to_fist(RigDigitJoint(digit, 3), 55);
      }
      break;
    }
    case RigPose::kSpread: {
      const double radial_deg[kNumRigDigits] = {15, 12, 0, -10, -20};
      q[RigDigitJoint(0, 0)] = abduct(radial_deg[0]);
      for (int digit = 1; digit < kNumRigDigits; ++digit)
        q[RigDigitJoint(digit, 1)] = abduct(radial_deg[digit]);
      break;
    }
    case RigPose::kIndexFlex45:
      for (int k = 1; k <= 3; ++k) q[RigDigitJoint(1, k)] = flex(45);
      break;
  }
  return q;
}

std::array<Eigen::Isometry3d, kNumRigJoints> PosedJointTransforms(
    const Skeleton& s, const std::array<Eigen::Quaterniond, kNumRigJoints>& pose) {
  std::array<Eigen::Isometry3d, kNumRigJoints> rest, posed;
  for (int j = 0; j < kNumRigJoints; ++j) {
    rest[j].setIdentity();
    rest[j].linear() = s.rotation[j];
    rest[j].translation() = s.position[j];
  }
  for (int j = 0; j < kNumRigJoints; ++j) {
    const int parent = RigJointParent(j);
    const Eigen::Isometry3d local =
        parent < 0 ? rest[j] : Eigen::Isometry3d(rest[parent].inverse() * rest[j]);
    posed[j] = (parent < 0 ? Eigen::Isometry3d::Identity() : posed[parent]) * local *
               Eigen::Isometry3d(pose[j].normalized().toRotationMatrix());
  }
  return posed;
}

}  // namespace handrig
