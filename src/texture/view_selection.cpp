// Candidate views per face, photo-consistency outliers and the Potts labelling (texture.h 1-4).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/median.h"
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

// Per view: the grey gradient magnitude (grey levels per pixel), the dilated mask and, per hand
// pixel of the undilated mask, its distance to the nearest background pixel (when asked).
struct ViewMaps {
  cv::Mat gradient;         // CV_32FC1
  cv::Mat mask;             // CV_8UC1 or empty
  cv::Mat inside_distance;  // CV_32FC1 px (0 on background) or empty
};

ViewMaps ComputeViewMaps(const TextureView& view, int dilation_px, bool inside_distance) {
  ViewMaps maps;
  cv::Mat grey, dx, dy;
  cv::cvtColor(view.image, grey, cv::COLOR_BGR2GRAY);
  cv::Sobel(grey, dx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(grey, dy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::magnitude(dx, dy, maps.gradient);
  if (!view.mask.empty()) {
    if (inside_distance)
      cv::distanceTransform(view.mask > 0, maps.inside_distance, cv::DIST_L2,
                            cv::DIST_MASK_PRECISE);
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

// True when a corner of the projected face is within `margin_faces` of its longest projected edge
// of the mask's border (corners inside the image).
bool AtSilhouette(const std::array<Eigen::Vector2f, 3>& p, const cv::Mat& inside_distance,
                  double margin_faces) {
  if (inside_distance.empty() || margin_faces <= 0) return false;
  const float edge = std::max({(p[1] - p[0]).norm(), (p[2] - p[1]).norm(), (p[0] - p[2]).norm()});
  const float margin = static_cast<float>(margin_faces) * std::max(edge, 1.0f);
  for (const Eigen::Vector2f& q : p)
    if (inside_distance.at<float>(static_cast<int>(q.y()), static_cast<int>(q.x())) < margin)
      return true;
  return false;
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
  const ViewMaps maps =
      ComputeViewMaps(view, options.mask_dilation_px, options.silhouette_margin_faces > 0);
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
    cand.at_silhouette = AtSilhouette(p, maps.inside_distance, options.silhouette_margin_faces);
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

}  // namespace

int PreferInteriorViews(Candidates* candidates) {
  int dropped = 0;
  for (std::vector<FaceCandidate>& cands : *candidates) {
    const auto at_silhouette = [](const FaceCandidate& c) { return c.at_silhouette; };
    if (std::all_of(cands.begin(), cands.end(), at_silhouette)) continue;
    const auto kept = std::remove_if(cands.begin(), cands.end(), at_silhouette);
    dropped += static_cast<int>(cands.end() - kept);
    cands.erase(kept, cands.end());
  }
  return dropped;
}

int RejectOutliers(const TextureOptions& options, Candidates* candidates) {
  int rejected = 0;
  for (std::vector<FaceCandidate>& cands : *candidates) {
    if (cands.size() < 3) continue;
    cv::Vec3f median;
    for (int ch = 0; ch < 3; ++ch) {
      std::vector<float> values;
      for (const FaceCandidate& c : cands) values.push_back(c.colour[ch]);
      median[ch] = UpperMedian(values, 0.0f);
    }
    std::vector<float> distance;
    for (const FaceCandidate& c : cands) distance.push_back(cv::norm(c.colour - median) / 255.0f);
    const float mad = 1.4826f * UpperMedian(distance, 0.0f);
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

namespace {

// The labelling energy: data costs per (face, candidate) and Potts costs per mesh edge.
struct LabellingEnergy {
  const Candidates& candidates;
  const MeshAdjacency& adjacency;
  std::vector<std::vector<float>> data;         // per face, per candidate
  std::vector<std::array<float, 3>> edge_cost;  // per face edge: Potts cost of a label change
  // Per face edge: index into edge_colours (-1: a border edge). Per mesh edge: the mean colour
  // along it in each view that is a candidate of one of its faces.
  std::vector<std::array<int, 3>> edge_of;
  std::vector<std::vector<std::pair<int, cv::Vec3f>>> edge_colours;
  float colour_weight = 0;  // per grey level of RMS colour difference along the edge

  // The cost of the edge k of face f between views a and b: the Potts cost times
  // 1 + colour_weight * (colour difference of the two views along the edge), so that seams run
  // where the photos agree (Lempitsky and Ivanov 2007). A metric in (a, b): expansion moves
  // stay exact.
  float Pairwise(int f, int k, int a, int b) const {
    if (a == b) return 0;
    float cost = edge_cost[f][k];
    if (colour_weight > 0 && edge_of[f][k] >= 0) {
      const cv::Vec3f* ca = nullptr;
      const cv::Vec3f* cb = nullptr;
      for (const auto& [view, colour] : edge_colours[edge_of[f][k]]) {
        if (view == a) ca = &colour;
        if (view == b) cb = &colour;
      }
      if (ca && cb)
        cost *= 1 + colour_weight * static_cast<float>(cv::norm(*ca - *cb)) / 1.7320508f;
    }
    return cost;
  }

  // Data cost of view `view` for face f; infinity when it is not a candidate.
  float Data(int f, int view) const {
    for (size_t i = 0; i < candidates[f].size(); ++i)
      if (candidates[f][i].view == view) return data[f][i];
    return std::numeric_limits<float>::infinity();
  }
  double Total(const std::vector<int>& labels) const {
    double e = 0;
    for (size_t f = 0; f < labels.size(); ++f) {
      if (labels[f] < 0) continue;
      e += Data(static_cast<int>(f), labels[f]);
      for (int k = 0; k < 3; ++k) {
        const int n = adjacency.face_neighbours[f][k];
        if (n > static_cast<int>(f) && labels[n] >= 0)
          e += Pairwise(static_cast<int>(f), k, labels[f], labels[n]);
      }
    }
    return e;
  }
};

// The mean colour along every mesh edge (3 samples) in the views that are candidates of its
// faces.
void AddEdgeColours(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                    const std::vector<std::vector<Eigen::Vector2f>>& projections,
                    LabellingEnergy* energy) {
  const auto& neighbours = energy->adjacency.face_neighbours;
  const int nf = static_cast<int>(neighbours.size());
  energy->edge_of.assign(nf, {-1, -1, -1});
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int n = neighbours[f][k];
      if (n < 0 || n < f) continue;
      const int edge = static_cast<int>(energy->edge_colours.size());
      energy->edge_of[f][k] = edge;
      for (int kn = 0; kn < 3; ++kn)
        if (neighbours[n][kn] == f) energy->edge_of[n][kn] = edge;
      std::vector<int> edge_views;
      for (const FaceCandidate& c : energy->candidates[f]) edge_views.push_back(c.view);
      for (const FaceCandidate& c : energy->candidates[n]) edge_views.push_back(c.view);
      std::sort(edge_views.begin(), edge_views.end());
      edge_views.erase(std::unique(edge_views.begin(), edge_views.end()), edge_views.end());
      const int a = mesh.faces[f][k], b = mesh.faces[f][(k + 1) % 3];
      std::vector<std::pair<int, cv::Vec3f>> colours;
      for (int v : edge_views) {
        cv::Vec3f sum(0, 0, 0);
        for (float t : {0.25f, 0.5f, 0.75f}) {
          const Eigen::Vector2f p = (1 - t) * projections[v][a] + t * projections[v][b];
          sum += SampleBilinear(views[v].image, p.x(), p.y());
        }
        colours.emplace_back(v, sum / 3.0f);
      }
      energy->edge_colours.push_back(std::move(colours));
    }
}

// Data cost: the gradient-magnitude integral the face loses against its best view, in units of
// the median face's best integral (so that a large or detailed face weighs more than a sliver);
// Potts cost: smoothness times the edge's length over the mean edge length.
LabellingEnergy MakeEnergy(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                           const std::vector<std::vector<Eigen::Vector2f>>& projections,
                           const Candidates& candidates, const MeshAdjacency& adjacency,
                           const TextureOptions& options) {
  const double smoothness = options.smoothness;
  LabellingEnergy energy{candidates, adjacency, {}, {}, {}, {}, 0};
  const size_t nf = candidates.size();
  std::vector<float> best(nf, 0), seen_best;
  for (size_t f = 0; f < nf; ++f) {
    for (const FaceCandidate& c : candidates[f]) best[f] = std::max(best[f], c.quality);
    if (!candidates[f].empty()) seen_best.push_back(best[f]);
  }
  const float reference = seen_best.empty() ? 1.0f : std::max(1e-6f, UpperMedian(seen_best, 1.0f));
  energy.data.resize(nf);
  for (size_t f = 0; f < nf; ++f)
    for (const FaceCandidate& c : candidates[f])
      energy.data[f].push_back((best[f] - c.quality) / reference);
  double length_sum = 0;
  long num_edges = 0;
  energy.edge_cost.resize(nf);
  for (size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const float length =
          (mesh.vertices[mesh.faces[f][k]] - mesh.vertices[mesh.faces[f][(k + 1) % 3]]).norm();
      energy.edge_cost[f][k] = length;
      length_sum += length;
      ++num_edges;
    }
  const double scale = smoothness * num_edges / std::max(1e-30, length_sum);
  for (auto& costs : energy.edge_cost)
    for (float& c : costs) c = static_cast<float>(c * scale);
  energy.colour_weight = static_cast<float>(options.seam_colour_weight);
  if (energy.colour_weight > 0) AddEdgeColours(mesh, views, projections, &energy);
  return energy;
}

// One alpha-expansion move (Boykov, Veksler, Zabih 2001): every face that has `alpha` as a
// candidate may switch to it; the optimal such move is a minimum cut. Returns true when the
// labelling changed.
bool ExpandLabel(const LabellingEnergy& energy, int alpha, std::vector<int>* labels) {
  const int nf = static_cast<int>(labels->size());
  std::vector<int> node_of(nf, -1), faces;
  for (int f = 0; f < nf; ++f)
    if ((*labels)[f] >= 0 && (*labels)[f] != alpha && std::isfinite(energy.Data(f, alpha))) {
      node_of[f] = static_cast<int>(faces.size());
      faces.push_back(f);
    }
  if (faces.empty()) return false;
  MinCut cut(static_cast<int>(faces.size()));
  // Source side: keep the label; sink side: take alpha.
  for (size_t i = 0; i < faces.size(); ++i) {
    const int f = faces[i], label = (*labels)[f];
    double keep = energy.Data(f, label), take = energy.Data(f, alpha);
    for (int k = 0; k < 3; ++k) {
      const int n = energy.adjacency.face_neighbours[f][k];
      if (n < 0 || (*labels)[n] < 0) continue;
      const int other = (*labels)[n];
      if (node_of[n] < 0) {  // a fixed neighbour (its label, or alpha already)
        keep += energy.Pairwise(f, k, label, other);
        take += energy.Pairwise(f, k, alpha, other);
      } else if (n > f) {
        // E(keep, keep) = A, E(keep, take) = B, E(take, keep) = C, E(take, take) = 0:
        // A + (C - A) x_f - C x_n + (B + C - A) (1 - x_f) x_n, B + C - A >= 0 (a metric).
        const double a = energy.Pairwise(f, k, label, other);
        const double b = energy.Pairwise(f, k, label, alpha);
        const double c = energy.Pairwise(f, k, alpha, other);
        take += c - a;
        cut.AddUnary(node_of[n], c, 0);
        cut.AddPairwise(static_cast<int>(i), node_of[n], std::max(0.0, b + c - a));
      }
    }
    cut.AddUnary(static_cast<int>(i), keep, take);
  }
  cut.Solve();
  bool changed = false;
  for (size_t i = 0; i < faces.size(); ++i)
    if (cut.OnSinkSide(static_cast<int>(i))) {
      (*labels)[faces[i]] = alpha;
      changed = true;
    }
  return changed;
}

// Charts (edge-connected faces of one view) smaller than min_faces move, whole, to the view of
// the neighbouring chart they share the longest border with, when that view sees all their
// faces. Returns the number of faces moved.
int MergeSmallCharts(const LabellingEnergy& energy, int min_faces, std::vector<int>* labels) {
  const int nf = static_cast<int>(labels->size());
  const auto& neighbours = energy.adjacency.face_neighbours;
  int moved = 0;
  for (int pass = 0; pass < 4; ++pass) {
    std::vector<int> chart_of(nf, -1);
    int moved_this_pass = 0;
    for (int seed = 0; seed < nf; ++seed) {
      if (chart_of[seed] >= 0 || (*labels)[seed] < 0) continue;
      const int label = (*labels)[seed];
      std::vector<int> faces = {seed};
      chart_of[seed] = seed;
      std::map<int, float> border;  // neighbouring view -> border length (Potts cost)
      for (size_t i = 0; i < faces.size(); ++i)
        for (int k = 0; k < 3; ++k) {
          const int n = neighbours[faces[i]][k];
          if (n < 0 || (*labels)[n] < 0) continue;
          if ((*labels)[n] != label) {
            border[(*labels)[n]] += energy.edge_cost[faces[i]][k];
          } else if (chart_of[n] < 0) {
            chart_of[n] = seed;
            faces.push_back(n);
          }
        }
      if (static_cast<int>(faces.size()) >= min_faces) continue;
      std::vector<std::pair<float, int>> order;
      for (const auto& [view, length] : border) order.emplace_back(-length, view);
      std::sort(order.begin(), order.end());
      for (const auto& [length, view] : order) {
        const bool sees_all = std::all_of(
            faces.begin(), faces.end(), [&](int f) { return std::isfinite(energy.Data(f, view)); });
        if (!sees_all) continue;
        for (int f : faces) (*labels)[f] = view;
        moved_this_pass += static_cast<int>(faces.size());
        break;
      }
    }
    moved += moved_this_pass;
    if (moved_this_pass == 0) break;
  }
  return moved;
}

}  // namespace

std::vector<int> SelectViews(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                             const std::vector<std::vector<Eigen::Vector2f>>& projections,
                             const Candidates& candidates, const MeshAdjacency& adjacency,
                             const TextureOptions& options, int* changes) {
  const int nf = static_cast<int>(candidates.size());
  const LabellingEnergy energy =
      MakeEnergy(mesh, views, projections, candidates, adjacency, options);
  std::vector<int> labels(nf, -1);
  int num_views = 0;
  for (int f = 0; f < nf; ++f) {
    float best = std::numeric_limits<float>::infinity();
    for (size_t i = 0; i < candidates[f].size(); ++i) {
      num_views = std::max(num_views, candidates[f][i].view + 1);
      if (energy.data[f][i] < best) {
        best = energy.data[f][i];
        labels[f] = candidates[f][i].view;
      }
    }
  }
  const std::vector<int> initial = labels;
  double e = energy.Total(labels);
  spdlog::debug("texture: labelling energy {:.1f} (best views)", e);
  for (int cycle = 0; cycle < options.expansion_cycles; ++cycle) {
    const double before = e;
    for (int alpha = 0; alpha < num_views; ++alpha) {
      std::vector<int> trial = labels;
      if (!ExpandLabel(energy, alpha, &trial)) continue;
      const double after = energy.Total(trial);
      if (after < e) {
        e = after;
        labels = std::move(trial);
      }
    }
    spdlog::debug("texture: expansion cycle {}: energy {:.1f}", cycle + 1, e);
    if (e > before - 1e-3 * std::abs(before)) break;  // < 0.1 %: converged
  }
  const int merged = MergeSmallCharts(energy, options.min_chart_faces, &labels);
  spdlog::debug("texture: {} faces of small charts merged into neighbours, energy {:.1f}", merged,
                energy.Total(labels));
  *changes = 0;
  for (int f = 0; f < nf; ++f) *changes += labels[f] != initial[f];
  return labels;
}

}  // namespace handrig::texture_internal
