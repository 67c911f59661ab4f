#include "handrig/mesh/mesh.h"

#include <meshoptimizer.h>
#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <unordered_map>

#include "cgal_ops.h"
#include "handrig/core/error.h"

namespace handrig {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Flips normals that face away from the majority of the cameras that saw the point.
size_t OrientNormalsTowardCameras(const MeshInput& in, std::vector<Eigen::Vector3d>* normals) {
  if (in.visibility.empty()) return 0;
  size_t flipped = 0;
  for (size_t i = 0; i < normals->size(); ++i) {
    const Eigen::Vector3d p = in.points.positions[i].cast<double>();
    int vote = 0;
    for (uint32_t c : in.visibility[i]) {
      if (c >= in.camera_centres.size()) continue;
      vote += (*normals)[i].dot(in.camera_centres[c] - p) >= 0 ? 1 : -1;
    }
    if (vote < 0) {
      (*normals)[i] = -(*normals)[i];
      ++flipped;
    }
  }
  return flipped;
}

struct Samples {
  std::vector<Eigen::Vector3d> points, normals;
};

// Mean position and mean normal per voxel of size `voxel` (noise down, density even).
Samples VoxelAverage(const std::vector<Eigen::Vector3d>& pts,
                     const std::vector<Eigen::Vector3d>& normals, double voxel) {
  struct Acc {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    int count = 0;
  };
  auto key = [voxel](const Eigen::Vector3d& p) {
    const int64_t x = static_cast<int64_t>(std::floor(p.x() / voxel)) & 0x1FFFFF;
    const int64_t y = static_cast<int64_t>(std::floor(p.y() / voxel)) & 0x1FFFFF;
    const int64_t z = static_cast<int64_t>(std::floor(p.z() / voxel)) & 0x1FFFFF;
    return (x << 42) | (y << 21) | z;
  };
  std::unordered_map<int64_t, Acc> grid;
  grid.reserve(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    Acc& a = grid[key(pts[i])];
    a.p += pts[i];
    a.n += normals[i];
    ++a.count;
  }
  Samples out;
  for (const auto& [k, a] : grid) {
    if (a.n.norm() < 1e-9) continue;  // opposite normals cancel: a thin sheet, skip
    out.points.push_back(a.p / a.count);
    out.normals.push_back(a.n.normalized());
  }
  return out;
}

// Andrew's monotone chain; counter-clockwise hull of 2D points.
std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

bool InsideConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& q) {
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d a = hull[i], b = hull[(i + 1) % hull.size()];
    if ((b - a).x() * (q - a).y() - (b - a).y() * (q - a).x() < 0) return false;
  }
  return true;
}

// Points on the cut plane inside the hull of the samples next to it, normals out of the hand.
size_t AddCapPoints(const CutPlane& cut, double spacing, Samples* s) {
  const Eigen::Vector3d n = cut.normal.normalized();
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  const Eigen::Vector3d origin = n * cut.offset;
  std::vector<Eigen::Vector2d> near;
  for (const auto& p : s->points) {
    const double d = n.dot(p) - cut.offset;
    if (d >= -spacing && d < 4 * spacing) near.emplace_back(u.dot(p - origin), v.dot(p - origin));
  }
  if (near.size() < 10) return 0;
  const std::vector<Eigen::Vector2d> hull = ConvexHull(near);
  Eigen::AlignedBox2d box;
  for (const auto& h : hull) box.extend(h);
  size_t added = 0;
  for (double a = box.min().x(); a <= box.max().x(); a += spacing)
    for (double b = box.min().y(); b <= box.max().y(); b += spacing) {
      if (!InsideConvex(hull, {a, b})) continue;
      s->points.push_back(origin + a * u + b * v);
      s->normals.push_back(-n);
      ++added;
    }
  return added;
}

// Vertex neighbours through edges.
std::vector<std::vector<int>> Neighbours(const TriangleMesh& m) {
  std::vector<std::vector<int>> nb(m.vertices.size());
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      nb[f[k]].push_back(f[(k + 1) % 3]);
      nb[f[k]].push_back(f[(k + 2) % 3]);
    }
  for (auto& n : nb) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  return nb;
}

// Taubin λ|μ smoothing with umbrella weights (no shrinkage to first order).
void TaubinSmooth(TriangleMesh* m, int iterations, double lambda, double mu) {
  const auto nb = Neighbours(*m);
  std::vector<Eigen::Vector3f> next(m->vertices.size());
  auto step = [&](double factor) {
    for (size_t i = 0; i < m->vertices.size(); ++i) {
      if (nb[i].empty()) {
        next[i] = m->vertices[i];
        continue;
      }
      Eigen::Vector3f mean = Eigen::Vector3f::Zero();
      for (int j : nb[i]) mean += m->vertices[j];
      mean /= static_cast<float>(nb[i].size());
      next[i] = m->vertices[i] + static_cast<float>(factor) * (mean - m->vertices[i]);
    }
    m->vertices.swap(next);
  };
  for (int it = 0; it < iterations; ++it) {
    step(lambda);
    step(mu);
  }
}

// meshoptimizer's quadric edge collapse to about target_faces, then unused vertices dropped.
void Decimate(TriangleMesh* m, int target_faces) {
  if (static_cast<int>(m->faces.size()) <= target_faces) return;
  std::vector<unsigned int> indices;
  indices.reserve(m->faces.size() * 3);
  for (const auto& f : m->faces)
    for (int k = 0; k < 3; ++k) indices.push_back(static_cast<unsigned int>(f[k]));
  std::vector<unsigned int> out(indices.size());
  float error = 0;
  const size_t n = meshopt_simplify(out.data(), indices.data(), indices.size(),
                                    m->vertices[0].data(), m->vertices.size(),
                                    sizeof(Eigen::Vector3f), static_cast<size_t>(target_faces) * 3,
                                    /*target_error=*/0.01f, 0, &error);
  out.resize(n);
  std::vector<int> remap(m->vertices.size(), -1);
  TriangleMesh r;
  for (size_t i = 0; i + 2 < out.size(); i += 3) {
    Eigen::Vector3i f;
    for (int k = 0; k < 3; ++k) {
      int& id = remap[out[i + k]];
      if (id < 0) {
        id = static_cast<int>(r.vertices.size());
        r.vertices.push_back(m->vertices[out[i + k]]);
      }
      f[k] = id;
    }
    r.faces.push_back(f);
  }
  *m = std::move(r);
}

void ComputeVertexNormals(TriangleMesh* m) {
  m->normals.assign(m->vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& f : m->faces) {
    const Eigen::Vector3f n =
        (m->vertices[f[1]] - m->vertices[f[0]]).cross(m->vertices[f[2]] - m->vertices[f[0]]);
    for (int k = 0; k < 3; ++k) m->normals[f[k]] += n;  // area weighted
  }
  for (auto& n : m->normals) n.normalize();
}

void FlipFaces(TriangleMesh* m) {
  for (auto& f : m->faces) std::swap(f[1], f[2]);
}

}  // namespace

MeshStats AnalyseMesh(const TriangleMesh& m) {
  MeshStats s;
  s.vertices = m.vertices.size();
  s.faces = m.faces.size();
  // Directed edge counts.
  std::map<std::pair<int, int>, int> directed;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      if (a != b) ++directed[{a, b}];
    }
  size_t misoriented = 0, edges = 0;
  std::map<std::pair<int, int>, int> undirected;
  for (const auto& [e, c] : directed)
    undirected[{std::min(e.first, e.second), std::max(e.first, e.second)}] += c;
  for (const auto& [e, c] : undirected) {
    ++edges;
    if (c == 1) ++s.boundary_edges;
    if (c > 2) ++s.non_manifold_edges;
    if (c == 2) {
      const auto it = directed.find(e);
      if (it != directed.end() && it->second != 1) ++misoriented;
    }
  }
  // Components through shared edges (union-find on faces via vertices of shared edges).
  std::vector<int> parent(m.faces.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::map<std::pair<int, int>, int> first_face;
  for (size_t i = 0; i < m.faces.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const int a = m.faces[i][k], b = m.faces[i][(k + 1) % 3];
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      const auto [it, inserted] = first_face.emplace(key, static_cast<int>(i));
      if (!inserted) parent[find(static_cast<int>(i))] = find(it->second);
    }
  for (size_t i = 0; i < parent.size(); ++i)
    s.components += find(static_cast<int>(i)) == static_cast<int>(i);
  s.watertight =
      s.faces > 0 && s.boundary_edges == 0 && s.non_manifold_edges == 0 && misoriented == 0;
  // Vertices used by faces (isolated vertices do not count for the Euler characteristic).
  std::vector<char> used(m.vertices.size(), 0);
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) used[f[k]] = 1;
  const long v = std::count(used.begin(), used.end(), 1);
  const long chi = v - static_cast<long>(edges) + static_cast<long>(s.faces);
  s.genus = s.watertight ? static_cast<int>((2 * s.components - chi) / 2) : 0;
  // Volume about the centroid: on a mesh with a hole (an open wrist cap) the signed volume about
  // a far origin has an arbitrary sign, about a point inside it stays that of the orientation.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : m.vertices) centroid += p.cast<double>();
  if (!m.vertices.empty()) centroid /= static_cast<double>(m.vertices.size());
  for (const auto& f : m.faces) {
    const Eigen::Vector3d a = m.vertices[f[0]].cast<double>() - centroid,
                          b = m.vertices[f[1]].cast<double>() - centroid,
                          c = m.vertices[f[2]].cast<double>() - centroid;
    s.volume += a.dot(b.cross(c)) / 6.0;
    s.area += 0.5 * (b - a).cross(c - a).norm();
  }
  return s;
}

void ClipMeshWithPlane(TriangleMesh* mesh, const CutPlane& plane) {
  mesh_internal::ClipWithPlane(mesh, plane.normal, plane.offset);
  mesh->normals.clear();
  mesh->colors.clear();
}

TriangleMesh ReconstructHandMesh(const MeshInput& in, const MeshOptions& options,
                                 MeshSummary* summary_out) {
  options.Check();
  const auto t0 = Clock::now();
  MeshSummary summary;
  summary.method = EnumToString(options.method);
  if (options.method == MeshMethod::kVisibility)
    throw Error("mesh: method visibility is not implemented yet",
                "only the Poisson mesher exists so far", "use --set mesh.method=poisson");
  const PointCloud& cloud = in.points;
  summary.input_points = cloud.size();
  if (cloud.size() < static_cast<size_t>(options.min_points))
    throw Error(
        "mesh: too few hand points (" + std::to_string(cloud.size()) + ")",
        "the segment stage kept fewer than mesh.min_points = " + std::to_string(options.min_points),
        "check the segment stage's summary");
  if (!cloud.HasNormals())
    throw Error("mesh: the hand points have no normals", "Poisson needs oriented points",
                "the fused cloud must carry normals (COLMAP's stereo_fusion writes them)");
  HR_CHECK(in.visibility.empty() || in.visibility.size() == cloud.size());
  HR_CHECK(in.metres_per_unit > 0);
  const double mm = 1e-3 / in.metres_per_unit;

  std::vector<Eigen::Vector3d> pts(cloud.size()), normals(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    pts[i] = cloud.positions[i].cast<double>();
    normals[i] = cloud.normals[i].cast<double>().normalized();
  }
  summary.flipped_normals = OrientNormalsTowardCameras(in, &normals);
  const double spacing = options.sample_spacing_mm * mm;
  Samples samples = VoxelAverage(pts, normals, spacing);
  if (in.wrist_cut) {
    // Samples beyond the cut would bulge the Poisson surface past the cap.
    Samples kept;
    for (size_t i = 0; i < samples.points.size(); ++i)
      if (in.wrist_cut->normal.dot(samples.points[i]) - in.wrist_cut->offset >= 0) {
        kept.points.push_back(samples.points[i]);
        kept.normals.push_back(samples.normals[i]);
      }
    samples = std::move(kept);
    summary.cap_points = AddCapPoints(*in.wrist_cut, spacing, &samples);
  }
  summary.poisson_points = samples.points.size();

  auto t = Clock::now();
  TriangleMesh mesh = mesh_internal::PoissonReconstruct(
      samples.points, samples.normals,
      {spacing, options.poisson_angle_deg, options.poisson_radius, options.poisson_distance});
  summary.seconds_poisson = Seconds(t);
  summary.raw_faces = mesh.faces.size();
  spdlog::info("mesh: Poisson on {} samples ({} cap) -> {} faces, {:.1f} s", summary.poisson_points,
               summary.cap_points, summary.raw_faces, summary.seconds_poisson);

  t = Clock::now();
  const auto repair = mesh_internal::RepairMesh(&mesh, options.max_hole_edges);
  summary.raw_components = repair.components;
  summary.holes_filled = repair.holes_filled;
  summary.holes_left = repair.holes_left;
  if (options.smooth_iterations > 0)
    TaubinSmooth(&mesh, options.smooth_iterations, options.smooth_lambda, options.smooth_mu);
  Decimate(&mesh, options.target_faces);
  if (in.wrist_cut) mesh_internal::ClipWithPlane(&mesh, in.wrist_cut->normal, in.wrist_cut->offset);
  for (const CutPlane& plane : in.support_planes) {
    const bool crosses =
        std::any_of(mesh.vertices.begin(), mesh.vertices.end(), [&](const auto& v) {
          return plane.normal.dot(v.template cast<double>()) - plane.offset < 0;
        });
    if (!crosses) continue;
    mesh_internal::ClipWithPlane(&mesh, plane.normal, plane.offset);
    ++summary.support_clips;
  }
  MeshStats stats = AnalyseMesh(mesh);
  if (!stats.watertight) {
    // Decimation or clipping left defects: one more repair pass.
    const auto again = mesh_internal::RepairMesh(&mesh, options.max_hole_edges);
    summary.holes_filled += again.holes_filled;
    summary.holes_left = again.holes_left;
    stats = AnalyseMesh(mesh);
  }
  if (stats.volume < 0) {
    FlipFaces(&mesh);
    stats.volume = -stats.volume;
  }
  ComputeVertexNormals(&mesh);
  summary.seconds_cleanup = Seconds(t);
  summary.final = stats;
  summary.volume_ml = stats.volume * std::pow(in.metres_per_unit, 3) * 1e6;
  if (!stats.watertight)
    summary.warnings.push_back("the mesh is not watertight (" +
                               std::to_string(stats.boundary_edges) + " boundary, " +
                               std::to_string(stats.non_manifold_edges) + " non-manifold edges)");
  if (stats.components != 1)
    summary.warnings.push_back(std::to_string(stats.components) + " components");
  summary.seconds_total = Seconds(t0);
  spdlog::info("mesh: {} faces, {} vertices, genus {}, {}watertight, {:.1f} ml, {:.1f} s",
               stats.faces, stats.vertices, stats.genus, stats.watertight ? "" : "NOT ",
               summary.volume_ml, summary.seconds_total);
  for (const auto& w : summary.warnings) spdlog::warn("mesh: {}", w);
  if (summary_out) *summary_out = summary;
  return mesh;
}

nlohmann::json ToJson(const MeshSummary& s) {
  return {{"method", s.method},
          {"input_points", s.input_points},
          {"flipped_normals", s.flipped_normals},
          {"poisson_points", s.poisson_points},
          {"cap_points", s.cap_points},
          {"support_clips", s.support_clips},
          {"raw_faces", s.raw_faces},
          {"raw_components", s.raw_components},
          {"holes_filled", s.holes_filled},
          {"holes_left", s.holes_left},
          {"faces", s.final.faces},
          {"vertices", s.final.vertices},
          {"components", s.final.components},
          {"genus", s.final.genus},
          {"watertight", s.final.watertight},
          {"volume_ml", s.volume_ml},
          {"seconds_poisson", s.seconds_poisson},
          {"seconds_cleanup", s.seconds_cleanup},
          {"seconds", s.seconds_total},
          {"warnings", s.warnings}};
}

}  // namespace handrig
