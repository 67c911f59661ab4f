#include "handrig/geometry/mesh_distance.h"

#include <algorithm>
#include <random>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"
#include "handrig/geometry/segment_distance.h"

namespace handrig {

namespace {

using Vec3 = Eigen::Vector3d;

Vec3 ClosestOnEdges(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 candidates[3] = {ClosestPointOnSegment(p, a, b), ClosestPointOnSegment(p, b, c),
                              ClosestPointOnSegment(p, c, a)};
  return *std::min_element(
      std::begin(candidates), std::end(candidates),
      [&](const Vec3& x, const Vec3& y) { return (x - p).squaredNorm() < (y - p).squaredNorm(); });
}

constexpr int kLeafSize = 4;

}  // namespace

Vec3 ClosestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0 && d1 - d3 > 0) return a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0 && d2 - d6 > 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0 && (d4 - d3) + (d5 - d6) > 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) return ClosestOnEdges(p, a, b, c);  // zero area: the triangle is its edges
  return a + (vb / sum) * ab + (vc / sum) * ac;
}

MeshDistance::MeshDistance(const std::vector<Eigen::Vector3f>& vertices,
                           const std::vector<Eigen::Vector3i>& faces) {
  triangles_.reserve(faces.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      HR_CHECK(faces[f][k] >= 0 && static_cast<size_t>(faces[f][k]) < vertices.size(),
               "MeshDistance: face index out of range");
    }
    triangles_.push_back({vertices[faces[f][0]].cast<double>(),
                          vertices[faces[f][1]].cast<double>(),
                          vertices[faces[f][2]].cast<double>(), static_cast<uint32_t>(f)});
  }
  if (!triangles_.empty()) {
    nodes_.reserve(2 * triangles_.size() / kLeafSize + 2);
    Build(0, static_cast<int>(triangles_.size()));
  }
}

// Median split of the triangles' centroids along the longest axis of their bounds.
int MeshDistance::Build(int first, int count) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d box, centroids;
  for (int i = first; i < first + count; ++i) {
    const Triangle& t = triangles_[i];
    box.extend(t.a).extend(t.b).extend(t.c);
    centroids.extend((t.a + t.b + t.c) / 3);
  }
  nodes_[index].box = box;
  if (count <= kLeafSize) {
    nodes_[index].first = first;
    nodes_[index].count = count;
    return index;
  }
  int axis;
  centroids.sizes().maxCoeff(&axis);
  const auto begin = triangles_.begin() + first;
  std::nth_element(begin, begin + count / 2, begin + count,
                   [axis](const Triangle& x, const Triangle& y) {
                     return (x.a + x.b + x.c)[axis] < (y.a + y.b + y.c)[axis];
                   });
  const int left = Build(first, count / 2);
  const int right = Build(first + count / 2, count - count / 2);
  nodes_[index].left = left;
  nodes_[index].right = right;
  return index;
}

MeshPoint MeshDistance::Closest(const Vec3& p, double max_distance) const {
  MeshPoint best;
  if (nodes_.empty()) return best;
  double best2 = max_distance * max_distance;
  // Depth-first, nearer child first; a node is skipped when its box is farther than the best.
  std::vector<std::pair<double, int>> stack = {{nodes_[0].box.squaredExteriorDistance(p), 0}};
  while (!stack.empty()) {
    const auto [box2, index] = stack.back();
    stack.pop_back();
    if (box2 > best2) continue;
    const Node& node = nodes_[index];
    if (node.left < 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const Triangle& t = triangles_[i];
        const Vec3 q = ClosestPointOnTriangle(p, t.a, t.b, t.c);
        const double d2 = (q - p).squaredNorm();
        if (d2 <= best2) {
          best2 = d2;
          best.point = q;
          best.triangle = t.face;
        }
      }
      continue;
    }
    const double left2 = nodes_[node.left].box.squaredExteriorDistance(p);
    const double right2 = nodes_[node.right].box.squaredExteriorDistance(p);
    if (left2 < right2) {
      stack.push_back({right2, node.right});
      stack.push_back({left2, node.left});
    } else {
      stack.push_back({left2, node.left});
      stack.push_back({right2, node.right});
    }
  }
  if (best.triangle != MeshPoint::kNone) best.distance = std::sqrt(best2);
  return best;
}

std::vector<double> MeshDistance::Distances(const std::vector<Vec3>& points,
                                            double max_distance) const {
  std::vector<double> distances(points.size());
  constexpr int kChunk = 1024;
  const int chunks = static_cast<int>((points.size() + kChunk - 1) / kChunk);
  ParallelFor(0, chunks, [&](int chunk) {
    const size_t end = std::min(points.size(), static_cast<size_t>(chunk + 1) * kChunk);
    for (size_t i = static_cast<size_t>(chunk) * kChunk; i < end; ++i) {
      distances[i] = Closest(points[i], max_distance).distance;
    }
  });
  return distances;
}

SurfaceSamples SampleSurface(const std::vector<Eigen::Vector3f>& vertices,
                             const std::vector<Eigen::Vector3i>& faces, size_t count,
                             uint64_t seed) {
  std::vector<double> cumulative_area;
  cumulative_area.reserve(faces.size());
  double total = 0;
  for (const auto& f : faces) {
    for (int k = 0; k < 3; ++k) {
      HR_CHECK(f[k] >= 0 && static_cast<size_t>(f[k]) < vertices.size(),
               "SampleSurface: face index out of range");
    }
    const Vec3 a = vertices[f[0]].cast<double>();
    total +=
        0.5 * (vertices[f[1]].cast<double>() - a).cross(vertices[f[2]].cast<double>() - a).norm();
    cumulative_area.push_back(total);
  }
  SurfaceSamples samples;
  if (!(total > 0)) return samples;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  samples.points.reserve(count);
  samples.faces.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    const double at = uniform(rng) * total;
    const size_t f =
        std::min<size_t>(std::upper_bound(cumulative_area.begin(), cumulative_area.end(), at) -
                             cumulative_area.begin(),
                         faces.size() - 1);
    // Uniform in the triangle: barycentrics (1 - sqrt(u), sqrt(u) (1 - v), sqrt(u) v).
    const double su = std::sqrt(uniform(rng)), v = uniform(rng);
    const Vec3 a = vertices[faces[f][0]].cast<double>();
    const Vec3 b = vertices[faces[f][1]].cast<double>();
    const Vec3 c = vertices[faces[f][2]].cast<double>();
    samples.points.push_back((1 - su) * a + su * (1 - v) * b + su * v * c);
    samples.faces.push_back(static_cast<uint32_t>(f));
  }
  return samples;
}

}  // namespace handrig
