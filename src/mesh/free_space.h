#pragma once
// The space the depth maps prove empty (free-space carving, as visibility meshers use the lines of
// sight: Labatut et al. 2009, Jancosek and Pajdla 2011). A depth-map pixel with z-depth D says
// that the segment from its camera to the surface it saw (the hand, the table or the backdrop) is
// empty: a world point p that projects to that pixel at z-depth z < D is in front of whatever the
// view saw there. Per view the evidence is D - z - margin (model units along the camera's z; > 0:
// empty); the free-space value is the k-th largest over the views with a valid depth at p's pixel
// (k = min_views): it is > 0 exactly when at least k views see p in front of their surface by more
// than the margin. Views whose depth is missing (<= 0) at p's pixel, or that do not see p in their
// image, say nothing; points with fewer than k such views are not carved (kNotCarved).
//
// The hand's own samples are splatted into every map first (discs of splat_radius, nearest
// depth wins): a view that did not see the hand where the samples say it is (MVS bleeding the
// table into a finger's edge, a wrong far depth inside a finger) has no say behind them, so the
// inside of a finger deeper than the samples' "seen" radius is never carved.
//
// D is the smallest valid depth of the 2x2 map pixels around p's position (bilinear neighbours):
// near a depth edge the nearer surface wins (MVS edges bleed either way by a pixel or two), and on
// a surface seen at a grazing angle the effective margin grows by the depth step of one pixel,
// which is where the depth noise grows too.
#include <Eigen/Core>
#include <vector>

#include "handrig/mesh/mesh.h"

namespace handrig::mesh_internal {

class FreeSpace {
 public:
  // Views without a depth map (width 0) or with no valid depth are left out. samples: the hand's
  // points; splat_radius and margin: model units.
  FreeSpace(const std::vector<MeshView>& views, const std::vector<Eigen::Vector3d>& samples,
            double splat_radius, int min_views, double margin);

  // Model units; > 0 in space at least min_views views see through. Thread-compatible.
  double SignedDistance(const Eigen::Vector3d& p) const;

  int num_views() const { return static_cast<int>(views_.size()); }

 private:
  struct View {
    PointProjector projector;
    FloatMap depth;                   // MeshView::depth with the samples splatted in
    double scale_x = 1, scale_y = 1;  // map pixels per camera pixel
  };
  // False when the view says nothing about p.
  bool ViewEvidence(const View& v, const Eigen::Vector3d& p, double* evidence) const;
  std::vector<View> views_;
  int min_views_ = 1;
  double margin_ = 0;
};

}  // namespace handrig::mesh_internal
