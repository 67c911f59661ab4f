#pragma once
// The finger tube prior: fingers are tubes, so the space under a finger that no camera saw is not
// filled down to the table (the "curtain" Poisson and the other bounds leave there).
//
// Per finger bone (index..pinky: MCP-PIP, PIP-DIP, DIP-TIP; thumb: MCP-IP, IP-TIP; the thumb's
// CMC-MCP is the thenar, palm, and left alone) the bone's axis direction u comes from its two
// joints (keypoints3d, ~6 mm error: their position is not trusted, only the direction and the
// slab between the joint planes). The seen samples in the slab, within search_radius of the
// joints' line and nearer to it than to any other part of the joint skeleton, are projected onto
// the plane perpendicular to u (the distal bones' only on their proximal 60 %: the fingertip's
// cap narrows the tube); a robust circle fit (RANSAC for the start, then Gauss-Newton with
// Huber weights) gives the axis offset c(t) = c0 + c1 t (t in [0, 1] along the bone, so a joint
// direction a few degrees off is absorbed) and the radius r.
//
// A bone is skipped (TubeFit::skipped says why) when it has too few samples, fewer than half of
// them are inliers, the inliers cover too short an arc about the axis, r is outside
// [min_radius, max_radius], the inliers' RMS residual is above max_rms, or the sample normals do
// not point away from the fitted axis.
//
// SignedDistance(p) (model units, > 0 outside) is the smallest rho - r - margin over the used
// tubes whose slab holds p (0 <= t <= 1; rho: p's distance to the fitted axis) when all of them
// are > 0 and the part of the skeleton nearest to p is a used tube of the same digit as one of
// them (the parts: every bone, fitted axes where fitted, and the palm: wrist to every digit base,
// and the MCP joints' chain);
// kNotCarved elsewhere (inside a tube, near the palm or an unfitted bone, outside every slab). The
// mesher applies it only where no sample is near (where points were seen they decide).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "mask_hull.h"  // kNotCarved

namespace handrig::mesh_internal {

struct TubeParams {
  double margin = 0;         // model units: the tube is r + margin
  double search_radius = 0;  // samples farther than this from the joints' line are not the bone's
  double min_radius = 0, max_radius = 0;  // plausible finger radii
  double max_rms = 0;                     // inliers' RMS residual of the circle fit
  double inlier = 0;                      // circle-fit inlier distance (RANSAC, arc, RMS)
  double min_arc_deg = 120;               // the inliers must cover this arc about the axis
  int min_samples = 30;
  double cleft_width = 0;  // model units: the cleft between neighbouring fingers; 0: none
};

struct TubeFit {
  int digit = 0, bone = 0;  // digit 0 thumb .. 4 pinky; bone 0 proximal .. 2 distal
  std::string name;         // "index MCP-PIP"
  Eigen::Vector3d a = Eigen::Vector3d::Zero();   // proximal joint
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();  // unit, proximal to distal
  double length = 0;                             // |b - a|
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitY(), e2 = Eigen::Vector3d::UnitZ();  // plane basis
  Eigen::Vector2d c0 = Eigen::Vector2d::Zero(), c1 = Eigen::Vector2d::Zero();    // axis offset
  double radius = 0;
  size_t samples = 0, inliers = 0;
  double rms = 0, arc_deg = 0;
  std::string skipped;  // empty: fitted and used
  // The fitted axis point at t (0 proximal joint plane, 1 distal).
  Eigen::Vector3d Axis(double t) const {
    const Eigen::Vector2d c = c0 + t * c1;
    return a + t * length * u + c.x() * e1 + c.y() * e2;
  }
  // p's t: its slab is 0 <= t <= 1.
  double Along(const Eigen::Vector3d& p) const { return (p - a).dot(u) / length; }
  // p's distance to the fitted axis, t = Along(p).
  double AxisDistance(const Eigen::Vector3d& p, double t) const {
    const Eigen::Vector3d x = p - a;
    return (Eigen::Vector2d(e1.dot(x), e2.dot(x)) - (c0 + t * c1)).norm();
  }
};

class TubePrior {
 public:
  // joints: 21 in MediaPipe order (core/hand_joints.h), empty optionals where missing; samples
  // and normals: the mesher's voxel-averaged oriented samples. Model units throughout.
  TubePrior(const std::vector<std::optional<Eigen::Vector3d>>& joints,
            const std::vector<Eigen::Vector3d>& samples,
            const std::vector<Eigen::Vector3d>& normals, const TubeParams& params);

  double SignedDistance(const Eigen::Vector3d& p) const;  // thread-compatible

  // The cleft between two neighbouring fingers (index..pinky) that lie closer together than two
  // tube margins, where SignedDistance leaves the gap filled (the tubes, fitted to the backs of
  // the fingers, are extrapolated sideways and often overlap): a slab cleft_width wide about the
  // surface halfway between the two tubes (where p's distances to both tube surfaces are equal),
  // within a margin plus half the width of both surfaces (outside them or inside), in the slabs of
  // used tubes of both fingers, distal to the web (the proximal bones' first kWebFraction), where
  // the skeleton part nearest to p is a bone of one of them. > 0 inside the slab (half the width
  // minus p's distance to the halfway surface), falling to -cleft_width / 2 at twice that distance;
  // kNotCarved elsewhere or when cleft_width is 0. The mesher applies it only where no sample is
  // near.
  double CleftDistance(const Eigen::Vector3d& p) const;

  const std::vector<TubeFit>& fits() const { return fits_; }  // every bone tried
  int num_used() const;

 private:
  struct Segment {
    Eigen::Vector3d a, b;
    int fit = -1;  // index into fits_ when it is a used tube
  };
  // The fit of the skeleton part nearest to p (-1: not a used tube).
  int NearestPartFit(const Eigen::Vector3d& p) const;

  std::vector<TubeFit> fits_;
  std::vector<Segment> parts_;  // the skeleton: every bone and the palm
  TubeParams params_;
};

// Robust circle fit with a linearly moving centre: points q_i at t_i. Returns false when RANSAC
// finds no plausible circle. Exposed for tests.
struct CircleFit {
  Eigen::Vector2d c0 = Eigen::Vector2d::Zero(), c1 = Eigen::Vector2d::Zero();
  double radius = 0;
  size_t inliers = 0;
  double rms = 0, arc_deg = 0;
};
bool FitMovingCircle(const std::vector<Eigen::Vector2d>& q, const std::vector<double>& t,
                     const TubeParams& params, CircleFit* fit);

}  // namespace handrig::mesh_internal
