#pragma once
// The synthetic hand: a smooth implicit surface around the skeleton of synth/hand_anatomy.h,
// meshed by marching cubes, placed palm down on the table.
//
// World frame (metres): z up, the table top is the plane z = 0, the wrist joint is above the
// origin, the fingers point along +y and the palm faces -z (down, onto the table). For a right hand
// the thumb is on the -x side, for a left hand (the mirror image, x -> -x) on the +x side. The hand
// is lifted so that its lowest surface point is table_gap_mm above the table.
//
// Joint convention: joints are bone-axis points (centres of rotation) inside the surface; a TIP
// joint is on the axis of the distal segment kTipInsetMm inside the end of the fingertip, so the
// distal pad's surface reaches kTipInsetMm beyond it (MediaPipe's TIP is at the fingertip end).
#include <Eigen/Core>
#include <array>

#include "handrig/geometry/marching_cubes.h"
#include "handrig/io/ply.h"
#include "handrig/synth/hand_anatomy.h"

namespace handrig {

inline constexpr double kTipInsetMm = 1.0;

struct HandOptions {
  HandPose pose = HandPose::kSpread;
  Handedness side = Handedness::kRight;
  double scale = 1.0;         // size relative to the 185 mm adult hand of hand_anatomy.h
  double voxel_mm = 0.7;      // marching-cubes grid spacing in the world, mm
  double table_gap_mm = 0.3;  // height of the lowest surface point above the table, mm
};

struct HandModel {
  HandPose pose = HandPose::kSpread;
  Handedness side = Handedness::kRight;
  double scale = 1.0;
  // World frame, metres (see above). dorsal: per joint the unit direction of the back of the bone
  // ending at it (nails face it). radius: surface radius of the digit at the joint, metres (0 for
  // the wrist).
  std::array<Eigen::Vector3d, kNumHandJoints> joints;
  std::array<Eigen::Vector3d, kNumHandJoints> dorsal;
  std::array<double, kNumHandJoints> radius;
  TriangleMesh mesh;  // world, metres; watertight, counter-clockwise outward, unit normals
  // World from hand frame: x_world = scale_m * mirror * x_hand_mm + offset (mirror = diag(-1,1,1)
  // for a left hand).
  double metres_per_hand_mm = 1e-3;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

// The signed distance of the hand's surface in the hand frame, millimetres (negative inside).
// It is the smooth union (polynomial smooth minimum) of tapered capsules per phalanx, metacarpal
// capsules and ellipsoids forming the palm, thenar and hypothenar eminences, and a forearm stub
// (~65 mm, cut flat); digits blend into the palm but not into each other.
class HandSurface {
 public:
  explicit HandSurface(const HandSkeleton& skeleton_mm);
  double Distance(const Eigen::Vector3d& p_mm) const;
  Eigen::AlignedBox3d Bounds() const;  // contains the surface, with a margin, mm

  struct RoundCone {
    Eigen::Vector3d a, b;
    double ra, rb;
  };
  struct Ellipsoid {
    Eigen::Vector3d centre;
    Eigen::Matrix3d axes;  // columns: unit axes
    Eigen::Vector3d radii;
  };

 private:
  struct Digit {
    std::array<RoundCone, 3> segments;
    std::array<Eigen::Vector4d, 2> knuckles;  // sphere centre, radius
    Eigen::Vector3d bound_centre;
    double bound_radius;
    double Distance(const Eigen::Vector3d& p) const;
  };
  double PalmDistance(const Eigen::Vector3d& p) const;
  std::vector<RoundCone> palm_cones_;
  std::vector<Ellipsoid> palm_ellipsoids_;
  RoundCone forearm_;  // in a space with z stretched by 1 / kForearmAspect
  std::array<Digit, kNumDigits> digits_;
  Eigen::AlignedBox3d bounds_;
};

// Builds skeleton, surface and mesh, mirrors for a left hand and places it on the table.
// Throws InputError on bad options.
HandModel BuildHand(const HandOptions& options);

// Signed distances of primitives (exposed for tests): negative inside.
double RoundConeDistance(const Eigen::Vector3d& p, const HandSurface::RoundCone& cone);
double EllipsoidDistance(const Eigen::Vector3d& p, const HandSurface::Ellipsoid& ellipsoid);
double SmoothMin(double a, double b, double k);  // polynomial smooth minimum, blend width k

}  // namespace handrig
