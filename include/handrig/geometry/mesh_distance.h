#pragma once
// Exact point-to-triangle-mesh distances (a bounding-volume hierarchy over the triangles, double
// precision) and uniform sampling of a mesh surface by area.
//
// Units and frame are those of the vertices. Faces index into the vertex array; their orientation
// does not matter here. Queries are thread-safe; Distances() runs on core's ParallelFor.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <vector>

namespace handrig {

// The point of triangle (a, b, c) closest to p (Ericson, Real-Time Collision Detection, 5.1.5).
// Degenerate triangles (zero area) are handled as their edges.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

struct MeshPoint {
  static constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
  double distance = std::numeric_limits<double>::infinity();
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // the closest surface point
  uint32_t triangle = kNone;                        // its face index; kNone when none found
};

class MeshDistance {
 public:
  // HR_CHECKs that face indices are valid. A mesh without faces answers every query with kNone.
  MeshDistance(const std::vector<Eigen::Vector3f>& vertices,
               const std::vector<Eigen::Vector3i>& faces);

  // The closest surface point to p among those within max_distance (else triangle == kNone).
  MeshPoint Closest(const Eigen::Vector3d& p,
                    double max_distance = std::numeric_limits<double>::infinity()) const;
  // Closest(p, max_distance).distance for each point, in parallel (infinity when none is found).
  std::vector<double> Distances(
      const std::vector<Eigen::Vector3d>& points,
      double max_distance = std::numeric_limits<double>::infinity()) const;

  size_t num_triangles() const { return triangles_.size(); }

 private:
  struct Triangle {
    Eigen::Vector3d a, b, c;
    uint32_t face;
  };
  struct Node {
    Eigen::AlignedBox3d box;
    int first = 0, count = 0;   // leaf: triangles_[first, first + count)
    int left = -1, right = -1;  // inner node: children in nodes_
  };
  int Build(int first, int count);

  std::vector<Triangle> triangles_;
  std::vector<Node> nodes_;
};

struct SurfaceSamples {
  std::vector<Eigen::Vector3d> points;
  std::vector<uint32_t> faces;  // the face each point lies on
};

// `count` points distributed uniformly by area over the faces (a face is picked with probability
// proportional to its area, the point uniformly inside it). Deterministic for a seed. Returns
// nothing when the total area is zero.
SurfaceSamples SampleSurface(const std::vector<Eigen::Vector3f>& vertices,
                             const std::vector<Eigen::Vector3i>& faces, size_t count,
                             uint64_t seed);

}  // namespace handrig
