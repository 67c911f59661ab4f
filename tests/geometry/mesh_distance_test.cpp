#include "handrig/geometry/mesh_distance.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>

namespace handrig {
namespace {

// A UV sphere of `radius` with `rings` x `segments` quads (poles as triangle fans).
void UvSphere(double radius, int rings, int segments, std::vector<Eigen::Vector3f>* vertices,
              std::vector<Eigen::Vector3i>* faces) {
  vertices->push_back(Eigen::Vector3f(0, 0, radius));
  for (int r = 1; r < rings; ++r) {
    const double theta = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * M_PI * s / segments;
      vertices->push_back(
          (radius * Eigen::Vector3d(std::sin(theta) * std::cos(phi),
                                    std::sin(theta) * std::sin(phi), std::cos(theta)))
              .cast<float>());
    }
  }
  vertices->push_back(Eigen::Vector3f(0, 0, -radius));
  const int south = static_cast<int>(vertices->size()) - 1;
  auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) {
    faces->emplace_back(0, ring(1, s), ring(1, s + 1));
    for (int r = 1; r + 1 < rings; ++r) {
      faces->emplace_back(ring(r, s), ring(r + 1, s), ring(r + 1, s + 1));
      faces->emplace_back(ring(r, s), ring(r + 1, s + 1), ring(r, s + 1));
    }
    faces->emplace_back(south, ring(rings - 1, s + 1), ring(rings - 1, s));
  }
}

TEST(ClosestPointOnTriangle, EachVoronoiRegion) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  struct Case {
    Eigen::Vector3d p, expected;
  };
  const Case cases[] = {
      {{0.2, 0.2, 1}, {0.2, 0.2, 0}},  // face
      {{-1, -1, 0.5}, {0, 0, 0}},      // vertex a
      {{2, -0.5, 0}, {1, 0, 0}},       // vertex b
      {{-0.1, 3, 0}, {0, 1, 0}},       // vertex c
      {{0.5, -1, 0}, {0.5, 0, 0}},     // edge ab
      {{-1, 0.5, 0}, {0, 0.5, 0}},     // edge ac
      {{1, 1, -2}, {0.5, 0.5, 0}},     // edge bc
  };
  for (const Case& c_ : cases) {
    EXPECT_NEAR((ClosestPointOnTriangle(c_.p, a, b, c) - c_.expected).norm(), 0, 1e-12)
        << c_.p.transpose();
  }
  // A degenerate triangle (segment from a to b) behaves as the segment.
  EXPECT_NEAR((ClosestPointOnTriangle({0.5, 1, 0}, a, b, b) - Eigen::Vector3d(0.5, 0, 0)).norm(), 0,
              1e-12);
}

TEST(MeshDistance, MatchesBruteForceOnASphere) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  UvSphere(1, 20, 40, &vertices, &faces);
  const MeshDistance distance(vertices, faces);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    double brute = std::numeric_limits<double>::infinity();
    for (const auto& f : faces) {
      const Eigen::Vector3d q =
          ClosestPointOnTriangle(p, vertices[f[0]].cast<double>(), vertices[f[1]].cast<double>(),
                                 vertices[f[2]].cast<double>());
      brute = std::min(brute, (q - p).norm());
    }
    const MeshPoint closest = distance.Closest(p);
    ASSERT_NE(closest.triangle, MeshPoint::kNone);
    EXPECT_NEAR(closest.distance, brute, 1e-12);
    EXPECT_NEAR((closest.point - p).norm(), brute, 1e-12);
  }
}

TEST(MeshDistance, MaxDistanceAndEmptyMesh) {
  const MeshDistance distance({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
  EXPECT_NEAR(distance.Closest({0.2, 0.2, 0.5}).distance, 0.5, 1e-12);
  EXPECT_EQ(distance.Closest({0.2, 0.2, 0.5}, 0.4).triangle, MeshPoint::kNone);
  const MeshDistance empty({}, {});
  EXPECT_TRUE(std::isinf(empty.Distances({{0, 0, 0}})[0]));
}

TEST(SampleSurface, UniformByAreaAndDeterministic) {
  // Two triangles, the second with three times the area of the first.
  const std::vector<Eigen::Vector3f> vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0},
                                                 {5, 0, 0}, {8, 0, 0}, {5, 1, 0}};
  const std::vector<Eigen::Vector3i> faces = {{0, 1, 2}, {3, 4, 5}};
  const SurfaceSamples samples = SampleSurface(vertices, faces, 40000, 7);
  ASSERT_EQ(samples.points.size(), 40000u);
  int on_second = 0;
  Eigen::Vector3d first_mean = Eigen::Vector3d::Zero();
  int on_first = 0;
  for (size_t i = 0; i < samples.points.size(); ++i) {
    if (samples.faces[i] == 1) {
      ++on_second;
    } else {
      first_mean += samples.points[i];
      ++on_first;
    }
  }
  EXPECT_NEAR(on_second / 40000.0, 0.75, 0.01);
  EXPECT_NEAR((first_mean / on_first - Eigen::Vector3d(1 / 3.0, 1 / 3.0, 0)).norm(), 0, 0.01);
  EXPECT_EQ(SampleSurface(vertices, faces, 100, 7).points,
            SampleSurface(vertices, faces, 100, 7).points);
}

// Not a speed assertion (DESIGN.md §5): prints the time of the evaluation's standard workload.
TEST(MeshDistance, TimesTwoHundredThousandQueriesOnAHundredThousandTriangles) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  UvSphere(1, 224, 224, &vertices, &faces);
  const auto start = std::chrono::steady_clock::now();
  const MeshDistance distance(vertices, faces);
  const auto built = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3d> points = SampleSurface(vertices, faces, 200000, 3).points;
  for (auto& p : points) p *= 1.001;
  const std::vector<double> d = distance.Distances(points);
  const auto queried = std::chrono::steady_clock::now();
  double max = 0;
  for (double x : d) max = std::max(max, x);
  EXPECT_LT(max, 1.5e-3);
  std::printf("%zu triangles: build %.3f s, 200k queries %.3f s\n", faces.size(),
              std::chrono::duration<double>(built - start).count(),
              std::chrono::duration<double>(queried - built).count());
}

}  // namespace
}  // namespace handrig
