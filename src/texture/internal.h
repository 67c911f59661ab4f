#pragma once
// Internals of the texture module shared by its .cpp files (not a public header).
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "handrig/texture/texture.h"

namespace handrig::texture_internal {

// Calls fn(col, row, b0, b1, b2) for every pixel whose centre (col + 0.5, row + 0.5) lies in the
// triangle p0 p1 p2 (continuous pixel coordinates, either winding), clipped to width x height;
// b are the barycentrics of the centre. Nothing for a degenerate triangle.
template <class Fn>
void RasteriseTriangle(const std::array<Eigen::Vector2f, 3>& p, int width, int height, Fn&& fn) {
  const float area = (p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x();
  if (std::abs(area) < 1e-12f) return;
  const float lo_x = std::min({p[0].x(), p[1].x(), p[2].x()});
  const float hi_x = std::max({p[0].x(), p[1].x(), p[2].x()});
  const float lo_y = std::min({p[0].y(), p[1].y(), p[2].y()});
  const float hi_y = std::max({p[0].y(), p[1].y(), p[2].y()});
  const int c0 = std::max(0, static_cast<int>(std::floor(lo_x - 0.5f)));
  const int c1 = std::min(width - 1, static_cast<int>(std::ceil(hi_x - 0.5f)));
  const int r0 = std::max(0, static_cast<int>(std::floor(lo_y - 0.5f)));
  const int r1 = std::min(height - 1, static_cast<int>(std::ceil(hi_y - 0.5f)));
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      const Eigen::Vector2f q(c + 0.5f, r + 0.5f);
      auto edge = [&](const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
        return ((b - a).x() * (q - a).y() - (b - a).y() * (q - a).x()) / area;
      };
      const float b0 = edge(p[1], p[2]), b1 = edge(p[2], p[0]), b2 = edge(p[0], p[1]);
      if (b0 >= 0 && b1 >= 0 && b2 >= 0) fn(c, r, b0, b1, b2);
    }
}

// Bilinear sample of a CV_8UC3 or CV_32FC3 image at continuous pixel coordinates (centres at
// +0.5), clamped to the border.
cv::Vec3f SampleBilinear(const cv::Mat& image, float x, float y);

struct MeshAdjacency {
  std::vector<std::array<int, 3>> face_neighbours;  // across edge (k, k+1); -1: border
  std::vector<std::vector<int>> vertex_neighbours;  // edge-connected vertices
};
MeshAdjacency BuildAdjacency(const TriangleMesh& mesh);

// Minimum s-t cut of a graph with non-negative pairwise costs (Dinic's max-flow): minimises
// sum of unary costs + sum of pairwise costs over binary node states (source or sink side).
class MinCut {
 public:
  explicit MinCut(int num_nodes);
  // Adds the cost a node pays on either side (any sign: only the difference goes into the graph).
  void AddUnary(int node, double cost_if_source_side, double cost_if_sink_side);
  // Adds `cost` (>= 0) paid when `from` is on the source side and `to` on the sink side.
  void AddPairwise(int from, int to, double cost);
  // Returns the minimum energy.
  double Solve();
  bool OnSinkSide(int node) const;

 private:
  struct Arc {
    int to, next;
    double residual;
  };
  static constexpr double kEpsilon = 1e-12;
  void AddArc(int from, int to, double capacity, double reverse_capacity);
  bool BuildLevels();
  double Augment();

  int num_nodes_, source_, sink_;
  double constant_ = 0;
  std::vector<int> head_, level_, current_;
  std::vector<Arc> arcs_;
  std::vector<bool> source_side_;
};

// A view that may texture a face.
struct FaceCandidate {
  int view = 0;
  float quality = 0;         // gradient magnitude integral (+1 per pixel) over the projection
  cv::Vec3f colour;          // mean BGR over the projection, 0..255
  bool back_facing = false;  // seen from the side opposite to its (b - a) x (c - a) normal
  bool at_silhouette = false;  // projects within silhouette_margin_faces of the mask's border
};
using Candidates = std::vector<std::vector<FaceCandidate>>;  // per face

// Steps 1-2 of texture.h. Vertex projections per view (continuous px; NaN when behind) go to
// `projections` ([view][vertex]).
Candidates CollectCandidates(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                             const TextureOptions& options,
                             std::vector<std::vector<Eigen::Vector2f>>* projections);
// Step 2b: drops the candidates at_silhouette of every face that has one that is not; returns
// the number dropped.
int PreferInteriorViews(Candidates* candidates);
// Step 3; returns the number of candidates dropped.
int RejectOutliers(const TextureOptions& options, Candidates* candidates);
// Step 4: a view per face (-1: no candidate); `changes` counts faces the smoothness moved.
std::vector<int> SelectViews(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                             const std::vector<std::vector<Eigen::Vector2f>>& projections,
                             const Candidates& candidates, const MeshAdjacency& adjacency,
                             const TextureOptions& options, int* changes);

// Steps 5-7: the atlas and UVs for a labelling.
TextureResult BuildAtlas(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                         const std::vector<int>& labels, const Candidates& candidates,
                         const MeshAdjacency& adjacency,
                         const std::vector<std::vector<Eigen::Vector2f>>& projections,
                         const TextureOptions& options);

}  // namespace handrig::texture_internal
