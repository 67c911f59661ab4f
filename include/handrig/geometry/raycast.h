#pragma once
// Ray casting against a static triangle mesh (embree 3; the only header that stands for embree).
//
// Units and frames are those of the vertices. A ray is origin + t * direction for t in
// [t_near, t_far]; with a unit direction t is the Euclidean distance. Geometry is single precision,
// as embree's.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

namespace handrig {

struct Ray {
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // need not be unit length
  float t_near = 0;
  float t_far = std::numeric_limits<float>::infinity();
};

struct RayHit {
  static constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

  bool hit() const { return triangle != kNone; }

  float distance = std::numeric_limits<float>::infinity();  // ray parameter t of the hit
  uint32_t triangle = kNone;     // index into the faces given to the RayCaster
  uint32_t geometry_id = kNone;  // the per-triangle label given to the RayCaster
  // Barycentrics: hit point = (1 - u - v) * v0 + u * v1 + v * v2 for face (v0, v1, v2).
  Eigen::Vector2f barycentric = Eigen::Vector2f::Zero();
  // Unit geometric normal (v1 - v0) x (v2 - v0) of the triangle: outward for counter-clockwise
  // faces; not flipped toward the ray.
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
};

class RayCaster {
 public:
  // Builds the acceleration structure. `geometry_ids` labels each face (empty: all 0). HR_CHECKs
  // that face indices are valid. Throws Error when embree fails (out of memory).
  RayCaster(const std::vector<Eigen::Vector3f>& vertices, const std::vector<Eigen::Vector3i>& faces,
            const std::vector<uint32_t>& geometry_ids = {});
  ~RayCaster();
  RayCaster(RayCaster&&) noexcept;
  RayCaster& operator=(RayCaster&&) noexcept;
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  // The nearest hit with t in [t_near, t_far], or a RayHit with hit() == false. Thread-safe.
  RayHit Intersect(const Ray& ray) const;
  // Intersect for many rays (embree packets of 16); hits.size() must equal rays.size().
  // Results equal those of Intersect ray by ray up to float rounding.
  void IntersectBatch(std::span<const Ray> rays, std::span<RayHit> hits) const;
  // True when anything is hit with t in [t_near, t_far] (shadow rays). Thread-safe.
  bool Occluded(const Ray& ray) const;

  size_t num_triangles() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handrig
