#pragma once
// The region allowed by the hand masks (a visual hull that tolerates bad masks), as a signed
// distance: for a world point p and each view that sees p inside its image, the distance from p's
// pixel to the mask border, converted to model units at p's depth (positive outside the mask).
// The hull value is the k-th largest of these (k = min_views): it is > 0 exactly when at least k
// views see p outside their mask. Points seen by fewer than k views are not carved (a large
// negative value).
//
// A view behind the wrist cut says nothing about a point in the shadow of the forearm
// (mesh/wrist_section.h): its mask calls the forearm and the sleeve "not hand", and they stand in
// front of the unseen underside of the wrist, which the masks would carve away otherwise.
#include <Eigen/Core>
#include <vector>

#include "handrig/mesh/mesh.h"
#include "wrist_section.h"

namespace handrig::mesh_internal {

class MaskHull {
 public:
  // Throws Error when a mask is not CV_8UC1 of its camera's size. forearm: null without a wrist
  // cut, else used in place (it must outlive the hull), its section widened by forearm_margin
  // (model units).
  MaskHull(const std::vector<MeshView>& views, int min_views, const WristSection* forearm,
           double forearm_margin);

  // Model units; > 0 outside the hull. Thread-compatible (const, no caches).
  double SignedDistance(const Eigen::Vector3d& p) const;

  int num_views() const { return static_cast<int>(views_.size()); }

 private:
  struct View {
    PointProjector projector;
    double focal = 1;  // px, mean of fx and fy
    int width = 0, height = 0;
    std::vector<float> sdf;  // px, row-major, > 0 outside the mask
    Eigen::Vector3d centre;  // the camera's, world
  };
  double ViewDistance(const View& v, const Eigen::Vector3d& p, bool* seen) const;
  std::vector<View> views_;
  int min_views_ = 1;
  const WristSection* forearm_ = nullptr;
  double forearm_margin_ = 0;
};

// A value that marks "not carved": far inside.
inline constexpr double kNotCarved = -1e30;

}  // namespace handrig::mesh_internal
