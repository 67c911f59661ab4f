#include "handrig/geometry/raycast.h"

#include <gtest/gtest.h>

#include <cmath>

namespace handrig {
namespace {

// The unit cube [0,1]^3, 12 triangles counter-clockwise seen from outside; face k has label k/2.
void UnitCube(std::vector<Eigen::Vector3f>* vertices, std::vector<Eigen::Vector3i>* faces,
              std::vector<uint32_t>* labels) {
  for (int i = 0; i < 8; ++i) vertices->emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (int q = 0; q < 6; ++q) {
    faces->emplace_back(quads[q][0], quads[q][1], quads[q][2]);
    faces->emplace_back(quads[q][0], quads[q][2], quads[q][3]);
    labels->push_back(q);
    labels->push_back(q);
  }
}

TEST(RayCaster, HitsAKnownTriangleWithExactBarycentrics) {
  const RayCaster caster({{0, 0, 1}, {2, 0, 1}, {0, 2, 1}}, {{0, 1, 2}}, {7});
  Ray ray;
  ray.origin = {0.5, 0.25, -1};
  ray.direction = {0, 0, 1};
  const RayHit hit = caster.Intersect(ray);
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.distance, 2, 1e-6);
  EXPECT_EQ(hit.triangle, 0u);
  EXPECT_EQ(hit.geometry_id, 7u);
  EXPECT_NEAR(hit.barycentric.x(), 0.25, 1e-6);   // weight of v1 = x / 2
  EXPECT_NEAR(hit.barycentric.y(), 0.125, 1e-6);  // weight of v2 = y / 2
  EXPECT_NEAR((hit.normal - Eigen::Vector3f(0, 0, 1)).norm(), 0, 1e-6);
}

TEST(RayCaster, MissesOutsideTheTriangleAndBeyondTFar) {
  const RayCaster caster({{0, 0, 1}, {2, 0, 1}, {0, 2, 1}}, {{0, 1, 2}});
  Ray ray;
  ray.origin = {1.5, 1.5, 0};
  EXPECT_FALSE(caster.Intersect(ray).hit());
  ray.origin = {0.5, 0.5, 0};
  ray.t_far = 0.9f;
  EXPECT_FALSE(caster.Intersect(ray).hit());
  EXPECT_FALSE(caster.Occluded(ray));
  ray.t_far = 1.1f;
  EXPECT_TRUE(caster.Occluded(ray));
}

TEST(RayCaster, UnitCubeFromEachSide) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  std::vector<uint32_t> labels;
  UnitCube(&vertices, &faces, &labels);
  const RayCaster caster(vertices, faces, labels);
  struct Case {
    Eigen::Vector3f origin, direction;
    float distance;
    uint32_t label;
    Eigen::Vector3f normal;
  };
  const Case cases[] = {
      {{0.3f, 0.6f, -2}, {0, 0, 1}, 2, 0, {0, 0, -1}},      // enters the z=0 face
      {{0.3f, 0.6f, 3}, {0, 0, -1}, 2, 1, {0, 0, 1}},       // enters the z=1 face
      {{0.2f, -1, 0.4f}, {0, 1, 0}, 1, 2, {0, -1, 0}},      // y=0
      {{5, 0.5f, 0.5f}, {-1, 0, 0}, 4, 5, {1, 0, 0}},       // x=1
      {{0.5f, 0.5f, 0.5f}, {0, 1, 0}, 0.5f, 3, {0, 1, 0}},  // from inside: exits through y=1
  };
  for (const Case& c : cases) {
    Ray ray;
    ray.origin = c.origin;
    ray.direction = c.direction;
    const RayHit hit = caster.Intersect(ray);
    ASSERT_TRUE(hit.hit());
    EXPECT_NEAR(hit.distance, c.distance, 1e-5);
    EXPECT_EQ(hit.geometry_id, c.label);
    EXPECT_NEAR((hit.normal - c.normal).norm(), 0, 1e-6);
    // The barycentric point is the hit point.
    const Eigen::Vector3i& f = faces[hit.triangle];
    const Eigen::Vector3f p = (1 - hit.barycentric.sum()) * vertices[f[0]] +
                              hit.barycentric.x() * vertices[f[1]] +
                              hit.barycentric.y() * vertices[f[2]];
    EXPECT_NEAR((p - (c.origin + hit.distance * c.direction)).norm(), 0, 1e-5);
  }
}

TEST(RayCaster, BatchEqualsSingleRays) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  std::vector<uint32_t> labels;
  UnitCube(&vertices, &faces, &labels);
  const RayCaster caster(vertices, faces, labels);
  std::vector<Ray> rays;
  for (int i = 0; i < 37; ++i) {  // not a multiple of the packet size
    Ray ray;
    ray.origin = {0.5f, 0.5f, -1};
    const float a = 0.05f * i;
    ray.direction = Eigen::Vector3f(std::sin(a), 0.3f * std::cos(3 * a), 1).normalized();
    rays.push_back(ray);
  }
  std::vector<RayHit> hits(rays.size());
  caster.IntersectBatch(rays, hits);
  int num_hits = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const RayHit single = caster.Intersect(rays[i]);
    ASSERT_EQ(hits[i].hit(), single.hit()) << i;
    if (!single.hit()) continue;
    ++num_hits;
    EXPECT_EQ(hits[i].triangle, single.triangle);
    EXPECT_NEAR(hits[i].distance, single.distance, 1e-6);
  }
  EXPECT_GT(num_hits, 10);
  EXPECT_LT(num_hits, 37);
}

TEST(RayCaster, EmptyMeshNeverHits) {
  const RayCaster caster({}, {});
  EXPECT_FALSE(caster.Intersect(Ray{}).hit());
  EXPECT_FALSE(caster.Occluded(Ray{}));
}

}  // namespace
}  // namespace handrig
