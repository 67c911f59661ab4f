// Candidate views per face, photo-consistency outliers and the Potts labelling (texture.h 1-4).
#include <spdlog/spdlog.h>

#include <map>
#include <mutex>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/progress.h"
#include "handrig/core/threads.h"
#include "handrig/geometry/raycast.h"
#include "internal.h"

namespace handrig::texture_internal {

cv::Vec3f SampleBilinear(const cv::Mat& image, float x, float y) {
  const float fx = std::clamp(x - 0.5f, 0.0f, static_cast<float>(image.cols - 1));
  const float fy = std::clamp(y - 0.5f, 0.0f, static_cast<float>(image.rows - 1));
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float ax = fx - x0, ay = fy - y0;
  auto at = [&](int r, int c) -> cv::Vec3f {
    if (image.type() == CV_32FC3) return image.at<cv::Vec3f>(r, c);
    return cv::Vec3f(image.at<cv::Vec3b>(r, c));
  };
  return (at(y0, x0) * (1 - ax) + at(y0, x1) * ax) * (1 - ay) +
         (at(y1, x0) * (1 - ax) + at(y1, x1) * ax) * ay;
}

MeshAdjacency BuildAdjacency(const TriangleMesh& mesh) {
  MeshAdjacency adj;
  const int nf = static_cast<int>(mesh.faces.size());
  adj.face_neighbours.assign(nf, {-1, -1, -1});
  adj.vertex_neighbours.assign(mesh.vertices.size(), {});
  std::map<std::pair<int, int>, std::pair<int, int>> edge_owner;  // (lo, hi) -> (face, k)
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.faces[f][k], b = mesh.faces[f][(k + 1) % 3];
      const auto key = std::minmax(a, b);
      auto [it, inserted] = edge_owner.emplace(key, std::pair{f, k});
      if (inserted) {
        adj.vertex_neighbours[a].push_back(b);
        adj.vertex_neighbours[b].push_back(a);
      } else if (it->second.first >= 0) {
        // Manifold edge: link the two faces. A third face on the edge stays unlinked.
        adj.face_neighbours[f][k] = it->second.first;
        adj.face_neighbours[it->second.first][it->second.second] = f;
        it->second.first = -1;
      }
    }
  return adj;
}

namespace {

struct FaceGeometry {
  std::vector<Eigen::Vector3f> centroid, normal;
};

FaceGeometry ComputeFaceGeometry(const TriangleMesh& mesh) {
  FaceGeometry g;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3f &a = mesh.vertices[f[0]], &b = mesh.vertices[f[1]],
                          &c = mesh.vertices[f[2]];
    g.centroid.push_back((a + b + c) / 3);
    const Eigen::Vector3f n = (b - a).cross(c - a);
    g.normal.push_back(n.norm() > 0 ? n.normalized() : Eigen::Vector3f::Zero());
  }
  return g;
}

// Per view: the grey gradient magnitude (grey levels per pixel) and the dilated mask.
struct ViewMaps {
  cv::Mat gradient;  // CV_32FC1
  cv::Mat mask;      // CV_8UC1 or empty
};

ViewMaps ComputeViewMaps(const TextureView& view, int dilation_px) {
  ViewMaps maps;
  cv::Mat grey, dx, dy;
  cv::cvtColor(view.image, grey, cv::COLOR_BGR2GRAY);
  cv::Sobel(grey, dx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(grey, dy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::magnitude(dx, dy, maps.gradient);
  if (!view.mask.empty()) {
    if (dilation_px > 0) {
      const cv::Mat kernel =
          cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * dilation_px + 1, 2 * dilation_px + 1});
      cv::dilate(view.mask, maps.mask, kernel);
    } else {
      maps.mask = view.mask;
    }
  }
  return maps;
}

std::vector<Eigen::Vector2f> ProjectVertices(const TriangleMesh& mesh, const TextureView& view) {
  std::vector<Eigen::Vector2f> out(mesh.vertices.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    Eigen::Vector2d px;
    out[i] =
        ProjectWorldPoint(view.camera, view.cam_from_world, mesh.vertices[i].cast<double>(), &px)
            ? px.cast<float>()
            : Eigen::Vector2f(nan, nan);
  }
  return out;
}

bool Inside(const Eigen::Vector2f& p, int width, int height) {
  return p.x() >= 0.5f && p.y() >= 0.5f && p.x() <= width - 0.5f && p.y() <= height - 0.5f;
}

// True when the segment from `point` (lifted off the surface along `normal`) to the camera centre
// hits the mesh.
bool IsOccluded(const RayCaster& caster, const Eigen::Vector3f& point,
                const Eigen::Vector3f& normal, const Eigen::Vector3f& centre) {
  const float distance = (centre - point).norm();
  Ray ray;
  ray.origin = point + normal * (1e-4f * distance);
  ray.direction = centre - ray.origin;
  ray.t_near = 1e-4f;
  ray.t_far = 1.0f;
  return caster.Occluded(ray);
}

struct ViewFaceScan {
  std::vector<std::pair<int, FaceCandidate>> candidates;
};

ViewFaceScan ScanView(const TriangleMesh& mesh, const FaceGeometry& geometry,
                      const RayCaster& caster, const TextureView& view, int view_index,
                      const std::vector<Eigen::Vector2f>& projected,
                      const TextureOptions& options) {
  ViewFaceScan scan;
  const ViewMaps maps = ComputeViewMaps(view, options.mask_dilation_px);
  const Eigen::Vector3f centre = CameraCenter(view.cam_from_world).cast<float>();
  const float min_cos = static_cast<float>(std::cos(options.max_view_angle_deg * M_PI / 180));
  const int w = view.camera.width, h = view.camera.height;
  int outside = 0, oblique = 0, unmasked = 0, hidden = 0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Eigen::Vector3i& face = mesh.faces[f];
    const std::array<Eigen::Vector2f, 3> p = {projected[face[0]], projected[face[1]],
                                              projected[face[2]]};
    if (!Inside(p[0], w, h) || !Inside(p[1], w, h) || !Inside(p[2], w, h)) {
      ++outside;
      continue;
    }
    // Two-sided: the face's side toward the camera counts (a back face is occluded by the
    // front of the hand anyway), so that a mesh oriented inward still textures.
    const Eigen::Vector3f to_camera = (centre - geometry.centroid[f]).normalized();
    const float cosine = geometry.normal[f].dot(to_camera);
    if (std::abs(cosine) < min_cos) {
      ++oblique;
      continue;
    }
    const Eigen::Vector3f normal = cosine > 0 ? geometry.normal[f] : -geometry.normal[f];
    const Eigen::Vector2f pc = (p[0] + p[1] + p[2]) / 3;
    if (!maps.mask.empty() &&
        maps.mask.at<uint8_t>(static_cast<int>(pc.y()), static_cast<int>(pc.x())) == 0) {
      ++unmasked;
      continue;
    }
    bool occluded = IsOccluded(caster, geometry.centroid[f], normal, centre);
    for (int k = 0; k < 3 && !occluded; ++k) {
      const Eigen::Vector3f corner = 0.9f * mesh.vertices[face[k]] + 0.1f * geometry.centroid[f];
      occluded = IsOccluded(caster, corner, normal, centre);
    }
    if (occluded) {
      ++hidden;
      continue;
    }
    double gradient = 0;
    cv::Vec3d colour(0, 0, 0);
    int pixels = 0;
    RasteriseTriangle(p, w, h, [&](int c, int r, float, float, float) {
      gradient += maps.gradient.at<float>(r, c) + 1.0;
      colour += cv::Vec3d(view.image.at<cv::Vec3b>(r, c));
      ++pixels;
    });
    FaceCandidate cand;
    cand.view = view_index;
    cand.back_facing = cosine < 0;
    if (pixels == 0) {  // smaller than a pixel: the centroid's values times the projected area
      const float area = 0.5f * std::abs((p[1] - p[0]).x() * (p[2] - p[0]).y() -
                                         (p[1] - p[0]).y() * (p[2] - p[0]).x());
      const Eigen::Vector2i q = pc.cast<int>();
      cand.quality = area * (maps.gradient.at<float>(q.y(), q.x()) + 1.0f);
      cand.colour = SampleBilinear(view.image, pc.x(), pc.y());
    } else {
      cand.quality = static_cast<float>(gradient);
      cand.colour = cv::Vec3f(colour / pixels);
    }
    scan.candidates.emplace_back(static_cast<int>(f), cand);
  }
  spdlog::debug(
      "texture: view {}: {} faces candidates; {} outside the image, {} turned away or "
      "oblique, {} outside the mask, {} occluded",
      view.name, scan.candidates.size(), outside, oblique, unmasked, hidden);
  return scan;
}

}  // namespace

Candidates CollectCandidates(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                             const TextureOptions& options,
                             std::vector<std::vector<Eigen::Vector2f>>* projections) {
  const FaceGeometry geometry = ComputeFaceGeometry(mesh);
  const RayCaster caster(mesh.vertices, mesh.faces);
  const int nv = static_cast<int>(views.size());
  projections->assign(nv, {});
  std::vector<ViewFaceScan> scans(nv);
  Progress progress("texture: views per face", nv);
  ParallelFor(0, nv, [&](int v) {
    (*projections)[v] = ProjectVertices(mesh, views[v]);
    scans[v] = ScanView(mesh, geometry, caster, views[v], v, (*projections)[v], options);
    progress.Tick();
  });
  Candidates candidates(mesh.faces.size());
  for (const ViewFaceScan& scan : scans)
    for (const auto& [f, cand] : scan.candidates) candidates[f].push_back(cand);
  return candidates;
}

namespace {

float Median(std::vector<float> values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  return values[mid];
}

}  // namespace

int RejectOutliers(const TextureOptions& options, Candidates* candidates) {
  int rejected = 0;
  for (std::vector<FaceCandidate>& cands : *candidates) {
    if (cands.size() < 3) continue;
    cv::Vec3f median;
    for (int ch = 0; ch < 3; ++ch) {
      std::vector<float> values;
      for (const FaceCandidate& c : cands) values.push_back(c.colour[ch]);
      median[ch] = Median(values);
    }
    std::vector<float> distance;
    for (const FaceCandidate& c : cands) distance.push_back(cv::norm(c.colour - median) / 255.0f);
    const float mad = 1.4826f * Median(distance);
    const float limit = std::max(static_cast<float>(options.outlier_min_distance),
                                 static_cast<float>(options.outlier_mad_factor) * mad);
    std::vector<FaceCandidate> kept;
    for (size_t i = 0; i < cands.size(); ++i)
      if (distance[i] <= limit) kept.push_back(cands[i]);
    rejected += static_cast<int>(cands.size() - kept.size());
    cands = std::move(kept);
  }
  return rejected;
}

std::vector<int> SelectViews(const Candidates& candidates, const MeshAdjacency& adjacency,
                             const TextureOptions& options, int* changes) {
  const int nf = static_cast<int>(candidates.size());
  std::vector<int> labels(nf, -1);
  std::vector<float> best(nf, 0);
  for (int f = 0; f < nf; ++f)
    for (const FaceCandidate& c : candidates[f])
      if (c.quality > best[f]) {
        best[f] = c.quality;
        labels[f] = c.view;
      }
  const std::vector<int> initial = labels;
  const float lambda = static_cast<float>(options.smoothness);
  for (int sweep = 0; sweep < options.icm_sweeps; ++sweep) {
    int changed = 0;
    for (int f = 0; f < nf; ++f) {
      if (candidates[f].size() < 2) continue;
      float best_cost = std::numeric_limits<float>::infinity();
      int best_label = labels[f];
      for (const FaceCandidate& c : candidates[f]) {
        float cost = 1 - c.quality / best[f];
        for (int n : adjacency.face_neighbours[f])
          if (n >= 0 && labels[n] != c.view) cost += lambda;
        if (cost < best_cost - 1e-6f || (cost <= best_cost + 1e-6f && c.view == labels[f])) {
          best_cost = cost;
          best_label = c.view;
        }
      }
      if (best_label != labels[f]) {
        labels[f] = best_label;
        ++changed;
      }
    }
    spdlog::debug("texture: ICM sweep {}: {} faces changed view", sweep + 1, changed);
    if (changed == 0) break;
  }
  *changes = 0;
  for (int f = 0; f < nf; ++f) *changes += labels[f] != initial[f];
  return labels;
}

}  // namespace handrig::texture_internal
