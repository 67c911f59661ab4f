// Charts, atlas packing, seam levelling and the colours of unseen faces (texture.h 5-7).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "handrig/core/error.h"
#include "internal.h"

namespace handrig::texture_internal {

namespace {

constexpr int kGap = 1;  // empty texels between packed rectangles
// Faces no view sees are grouped into charts whose normals lie within this cone around the
// seed face's normal, laid out by orthographic projection along it (no triangle flips) ...
constexpr float kUnseenConeDeg = 50;
// ... at this fraction of the seen charts' median texel density (their colour is smooth).
constexpr float kUnseenDensity = 0.5f;

struct Chart {
  // The layout: UVs are the projection into this view, or (-1) the orthographic projection onto
  // the plane (axis_u, axis_v) at `density` pixels per world unit, minus `offset`.
  int view = -1;
  Eigen::Vector3f axis_u = Eigen::Vector3f::UnitX(), axis_v = Eigen::Vector3f::UnitY();
  float density = 1;
  Eigen::Vector2f offset = Eigen::Vector2f::Zero();
  std::vector<int> faces;  // each face's colour comes from labels[face] (-1: diffusion)
  cv::Rect roi;            // in the layout's pixels
  cv::Size size;           // in the atlas, texels
  cv::Point position;      // top-left in the atlas
};

// The position of a vertex in a chart's layout pixels (NaN when behind the layout's camera).
Eigen::Vector2f ChartPixel(const TriangleMesh& mesh, const Chart& c,
                           const std::vector<std::vector<Eigen::Vector2f>>& projections,
                           int vertex) {
  if (c.view >= 0) return projections[c.view][vertex];
  const Eigen::Vector3f& p = mesh.vertices[vertex];
  return Eigen::Vector2f(p.dot(c.axis_u), p.dot(c.axis_v)) * c.density - c.offset;
}

Eigen::Vector3f FaceNormal(const TriangleMesh& mesh, int f) {
  const Eigen::Vector3i& t = mesh.faces[f];
  const Eigen::Vector3f n =
      (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
  return n.norm() > 0 ? n.normalized() : Eigen::Vector3f::UnitZ();
}

float SignedArea(const std::array<Eigen::Vector2f, 3>& p) {
  return 0.5f * ((p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x());
}

std::array<Eigen::Vector2f, 3> FacePixels(const TriangleMesh& mesh, const Chart& c,
                                          const std::vector<std::vector<Eigen::Vector2f>>& proj,
                                          int f) {
  return {ChartPixel(mesh, c, proj, mesh.faces[f][0]), ChartPixel(mesh, c, proj, mesh.faces[f][1]),
          ChartPixel(mesh, c, proj, mesh.faces[f][2])};
}

// Pixels per world unit of the seen faces in their views (median of the projected edge lengths
// over the 3D ones).
float SeenPixelDensity(const TriangleMesh& mesh, const std::vector<int>& labels,
                       const std::vector<std::vector<Eigen::Vector2f>>& projections) {
  std::vector<float> ratios;
  for (size_t f = 0; f < labels.size(); ++f) {
    if (labels[f] < 0) continue;
    const Eigen::Vector3i& t = mesh.faces[f];
    float px = 0, world = 0;
    for (int k = 0; k < 3; ++k) {
      px += (projections[labels[f]][t[k]] - projections[labels[f]][t[(k + 1) % 3]]).norm();
      world += (mesh.vertices[t[k]] - mesh.vertices[t[(k + 1) % 3]]).norm();
    }
    if (world > 0) ratios.push_back(px / world);
  }
  if (ratios.empty()) return 1;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return ratios[ratios.size() / 2];
}

// Segments: edge-connected faces with the same view (laid out in that view); faces no view sees
// in edge-connected groups whose normals are within kUnseenConeDeg of their seed's (laid out on
// the plane normal to the seed's normal at kUnseenDensity times the seen pixel density).
std::vector<Chart> FindSegments(const TriangleMesh& mesh, const std::vector<int>& labels,
                                const MeshAdjacency& adjacency,
                                const std::vector<std::vector<Eigen::Vector2f>>& projections) {
  const int nf = static_cast<int>(labels.size());
  const float min_cos = std::cos(kUnseenConeDeg * static_cast<float>(M_PI) / 180);
  const float unseen_density = kUnseenDensity * SeenPixelDensity(mesh, labels, projections);
  std::vector<int> segment_of(nf, -1);
  std::vector<Chart> segments;
  for (int seed = 0; seed < nf; ++seed) {
    if (segment_of[seed] >= 0) continue;
    Chart segment;
    segment.view = labels[seed];
    segment_of[seed] = static_cast<int>(segments.size());
    segment.faces.push_back(seed);
    const Eigen::Vector3f axis = FaceNormal(mesh, seed);
    for (size_t i = 0; i < segment.faces.size(); ++i)
      for (int n : adjacency.face_neighbours[segment.faces[i]])
        if (n >= 0 && segment_of[n] < 0 && labels[n] == segment.view &&
            (segment.view >= 0 || FaceNormal(mesh, n).dot(axis) >= min_cos)) {
          segment_of[n] = segment_of[seed];
          segment.faces.push_back(n);
        }
    if (segment.view < 0) {
      segment.axis_u = axis.unitOrthogonal();
      segment.axis_v = axis.cross(segment.axis_u);
      segment.density = unseen_density;
    }
    segments.push_back(std::move(segment));
  }
  return segments;
}

// Which layout pixels a chart's faces cover (pixel centres inside a projected triangle), over a
// box that grows with the chart.
class Occupancy {
 public:
  void Add(const std::array<Eigen::Vector2f, 3>& p) { Mark(p, 1); }
  // Marks a guest face tentatively; returns the number of pixels it shares with the chart.
  int AddTentative(const std::array<Eigen::Vector2f, 3>& p) { return Mark(p, 2); }
  void Commit() { bits_.setTo(1, bits_ == 2); }
  void Rollback() { bits_.setTo(0, bits_ == 2); }

 private:
  int Mark(const std::array<Eigen::Vector2f, 3>& p, uint8_t value) {
    const cv::Rect box = Box(p);
    if ((box & box_) != box) Grow(box);
    std::array<Eigen::Vector2f, 3> local;
    for (int k = 0; k < 3; ++k) local[k] = p[k] - Eigen::Vector2f(box_.x, box_.y);
    int shared = 0;
    RasteriseTriangle(local, box_.width, box_.height, [&](int x, int y, float, float, float) {
      uint8_t& b = bits_.at<uint8_t>(y, x);
      if (b)
        ++shared;
      else
        b = value;
    });
    return shared;
  }
  static cv::Rect Box(const std::array<Eigen::Vector2f, 3>& p) {
    const float lo_x = std::min({p[0].x(), p[1].x(), p[2].x()});
    const float lo_y = std::min({p[0].y(), p[1].y(), p[2].y()});
    const float hi_x = std::max({p[0].x(), p[1].x(), p[2].x()});
    const float hi_y = std::max({p[0].y(), p[1].y(), p[2].y()});
    const int x0 = static_cast<int>(std::floor(lo_x)) - 1,
              y0 = static_cast<int>(std::floor(lo_y)) - 1;
    return {x0, y0, static_cast<int>(std::ceil(hi_x)) + 2 - x0,
            static_cast<int>(std::ceil(hi_y)) + 2 - y0};
  }
  void Grow(const cv::Rect& box) {
    const int margin = 32;
    cv::Rect grown = box_.area() ? (box_ | box) : box;
    grown = {grown.x - margin, grown.y - margin, grown.width + 2 * margin,
             grown.height + 2 * margin};
    cv::Mat bits(grown.size(), CV_8UC1, cv::Scalar(0));
    if (box_.area())
      bits_.copyTo(bits(cv::Rect(box_.x - grown.x, box_.y - grown.y, box_.width, box_.height)));
    bits_ = bits;
    box_ = grown;
  }
  cv::Rect box_;
  cv::Mat bits_;
};

// Small charts (fewer than min_faces faces) join a neighbouring chart at least as large when
// that chart's layout can carry all their faces: in front of its camera and inside its image,
// facing the same way as the chart's own faces, not overlapping its faces (at most 1 pixel per
// face), and for a face some view sees, at no less than kMinAreaRatio of that view's projected
// area (resolution). The faces keep their colour source: the UV charts get few and large while
// the view labelling stays as chosen. Returns the number of faces moved.
constexpr float kMinAreaRatio = 0.25f;

int AbsorbSmallCharts(const TriangleMesh& mesh, const std::vector<int>& labels,
                      const MeshAdjacency& adjacency, const std::vector<TextureView>& views,
                      const std::vector<std::vector<Eigen::Vector2f>>& projections, int min_faces,
                      std::vector<Chart>* charts) {
  const int nf = static_cast<int>(labels.size());
  std::vector<int> chart_of(nf, -1);
  for (size_t ci = 0; ci < charts->size(); ++ci)
    for (int f : (*charts)[ci].faces) chart_of[f] = static_cast<int>(ci);
  std::vector<float> orientation(charts->size(), 0);  // sign of the faces' layout area
  for (size_t ci = 0; ci < charts->size(); ++ci)
    for (int f : (*charts)[ci].faces) {
      const float a = SignedArea(FacePixels(mesh, (*charts)[ci], projections, f));
      if (std::isfinite(a)) orientation[ci] += a;
    }
  std::map<int, Occupancy> occupancy;  // built when a chart first hosts
  auto occupancy_of = [&](int ci) -> Occupancy& {
    auto [it, inserted] = occupancy.try_emplace(ci);
    if (inserted)
      for (int f : (*charts)[ci].faces)
        it->second.Add(FacePixels(mesh, (*charts)[ci], projections, f));
    return it->second;
  };
  auto fits = [&](const Chart& host, float host_orientation, int f) {
    const std::array<Eigen::Vector2f, 3> p = FacePixels(mesh, host, projections, f);
    for (int k = 0; k < 3; ++k) {
      if (!p[k].allFinite()) return false;
      if (host.view >= 0 &&
          (p[k].x() < 0.5f || p[k].y() < 0.5f || p[k].x() > views[host.view].image.cols - 0.5f ||
           p[k].y() > views[host.view].image.rows - 0.5f))
        return false;
    }
    // A face no view sees may lie folded in the layout (its colour is smooth) but not overlap.
    const float area = SignedArea(p);
    if (labels[f] >= 0 && area * host_orientation <= 0) return false;
    if (labels[f] >= 0) {
      Chart source;
      source.view = labels[f];
      const float source_area = std::abs(SignedArea(FacePixels(mesh, source, projections, f)));
      if (std::abs(area) < kMinAreaRatio * source_area) return false;
    }
    return true;
  };
  int moved = 0;
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<int> order;
    for (size_t ci = 0; ci < charts->size(); ++ci)
      if (!(*charts)[ci].faces.empty() && static_cast<int>((*charts)[ci].faces.size()) < min_faces)
        order.push_back(static_cast<int>(ci));
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return (*charts)[a].faces.size() < (*charts)[b].faces.size();
    });
    int moved_this_pass = 0;
    for (int guest : order) {
      Chart& g = (*charts)[guest];
      if (g.faces.empty() || static_cast<int>(g.faces.size()) >= min_faces) continue;
      std::map<int, int> border;  // neighbouring chart -> shared edges
      for (int f : g.faces)
        for (int n : adjacency.face_neighbours[f])
          if (n >= 0 && chart_of[n] != guest) ++border[chart_of[n]];
      std::vector<std::pair<int, int>> hosts;
      for (const auto& [ci, edges] : border)
        if ((*charts)[ci].faces.size() >= g.faces.size()) hosts.emplace_back(-edges, ci);
      std::sort(hosts.begin(), hosts.end());
      for (const auto& [edges, host] : hosts) {
        Chart& h = (*charts)[host];
        if (!std::all_of(g.faces.begin(), g.faces.end(),
                         [&](int f) { return fits(h, orientation[host], f); }))
          continue;
        Occupancy& occ = occupancy_of(host);
        bool overlaps = false;
        for (int f : g.faces)
          if (occ.AddTentative(FacePixels(mesh, h, projections, f)) > 1) {
            overlaps = true;
            break;
          }
        if (overlaps) {
          occ.Rollback();
          continue;
        }
        occ.Commit();
        for (int f : g.faces) {
          chart_of[f] = host;
          h.faces.push_back(f);
          orientation[host] += SignedArea(FacePixels(mesh, h, projections, f));
        }
        moved_this_pass += static_cast<int>(g.faces.size());
        g.faces.clear();
        occupancy.erase(guest);
        break;
      }
    }
    moved += moved_this_pass;
    if (moved_this_pass == 0) break;
  }
  charts->erase(std::remove_if(charts->begin(), charts->end(),
                               [](const Chart& c) { return c.faces.empty(); }),
                charts->end());
  return moved;
}

void SetChartRois(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                  const std::vector<std::vector<Eigen::Vector2f>>& projections, int padding,
                  std::vector<Chart>* charts) {
  for (Chart& chart : *charts) {
    float lo_x = 1e30f, lo_y = 1e30f, hi_x = -1e30f, hi_y = -1e30f;
    for (int f : chart.faces)
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2f p = ChartPixel(mesh, chart, projections, mesh.faces[f][k]);
        lo_x = std::min(lo_x, p.x());
        lo_y = std::min(lo_y, p.y());
        hi_x = std::max(hi_x, p.x());
        hi_y = std::max(hi_y, p.y());
      }
    if (chart.view < 0) {  // shift the plane so that the box starts at (0, 0)
      chart.offset += Eigen::Vector2f(std::floor(lo_x) - padding, std::floor(lo_y) - padding);
      chart.roi = cv::Rect(0, 0, static_cast<int>(std::ceil(hi_x) - std::floor(lo_x)) + 2 * padding,
                           static_cast<int>(std::ceil(hi_y) - std::floor(lo_y)) + 2 * padding);
      continue;
    }
    const cv::Rect image(0, 0, views[chart.view].image.cols, views[chart.view].image.rows);
    const int x0 = static_cast<int>(std::floor(lo_x)) - padding;
    const int y0 = static_cast<int>(std::floor(lo_y)) - padding;
    const int x1 = static_cast<int>(std::ceil(hi_x)) + padding;
    const int y1 = static_cast<int>(std::ceil(hi_y)) + padding;
    chart.roi = cv::Rect(x0, y0, x1 - x0, y1 - y0) & image;
  }
}

void SetChartSizes(double scale, std::vector<Chart>* charts) {
  for (Chart& chart : *charts)
    chart.size = cv::Size(std::max(1, static_cast<int>(std::ceil(chart.roi.width * scale))),
                          std::max(1, static_cast<int>(std::ceil(chart.roi.height * scale))));
}

// Shelf packing, tallest first; false when the charts do not fit into side x side.
bool Pack(int side, std::vector<Chart>* charts) {
  std::vector<int> order(charts->size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return (*charts)[a].size.height > (*charts)[b].size.height;
  });
  int x = 0, y = 0, shelf = 0;
  for (int i : order) {
    Chart& c = (*charts)[i];
    if (c.size.width > side) return false;
    if (x + c.size.width > side) {
      x = 0;
      y += shelf + kGap;
      shelf = 0;
    }
    if (y + c.size.height > side) return false;
    c.position = {x, y};
    x += c.size.width + kGap;
    shelf = std::max(shelf, c.size.height);
  }
  return true;
}

int NextPowerOfTwo(double x) {
  int p = 64;
  while (p < x) p *= 2;
  return p;
}

// Picks the atlas side and the texel scale, and packs the charts.
std::pair<int, double> PackAtlas(const TextureOptions& options, std::vector<Chart>* charts) {
  double scale = options.texels_per_pixel;
  for (int attempt = 0; attempt < 60; ++attempt) {
    SetChartSizes(scale, charts);
    double area = 0;
    for (const Chart& c : *charts) area += double(c.size.width + kGap) * (c.size.height + kGap);
    for (int side = NextPowerOfTwo(std::sqrt(area)); side <= options.atlas_size; side *= 2)
      if (Pack(side, charts)) return {side, scale};
    scale *= std::min(0.95, std::sqrt(double(options.atlas_size) * options.atlas_size / area));
  }
  throw Error("texture: the charts do not fit into the atlas",
              fmt::format("{} charts at texture.atlas_size {}", charts->size(), options.atlas_size),
              "raise texture.atlas_size");
}

// Atlas texel coordinates (continuous) of a pixel position in a chart's view.
Eigen::Vector2f AtlasPoint(const Chart& c, double scale, const Eigen::Vector2f& pixel) {
  return {static_cast<float>(c.position.x + (pixel.x() - c.roi.x) * scale),
          static_cast<float>(c.position.y + (pixel.y() - c.roi.y) * scale)};
}

void CopyChart(const Chart& c, const cv::Mat& image, double scale, cv::Mat* atlas) {
  cv::Mat dst = (*atlas)(cv::Rect(c.position, c.size));
  if (std::abs(scale - 1) < 1e-9) {
    image(c.roi).copyTo(dst(cv::Rect(0, 0, c.roi.width, c.roi.height)));
    return;
  }
  // dst continuous x = (src continuous x) * scale; OpenCV's integer pixel centres are at -0.5.
  cv::Mat src = image(c.roi);
  if (scale < 1) {  // into a new image: src shares the photo's pixels
    cv::Mat blurred;
    cv::GaussianBlur(src, blurred, {0, 0}, 0.5 / scale);
    src = blurred;
  }
  const double offset = 0.5 * scale - 0.5;
  const cv::Matx23d m(scale, 0, offset, 0, scale, offset);
  cv::warpAffine(src, dst, m, c.size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
}

// The colour of a vertex in a view: bilinear samples averaged over a 3x3 pixel neighbourhood.
cv::Vec3f VertexColour(const cv::Mat& image, const Eigen::Vector2f& p) {
  cv::Vec3f sum(0, 0, 0);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) sum += SampleBilinear(image, p.x() + dx, p.y() + dy);
  return sum / 9.0f;
}

// Seam levelling: an additive correction per (vertex, chart) unknown.
struct Levelling {
  std::vector<std::map<int, int>> unknown;  // per vertex: chart -> unknown index
  std::vector<cv::Vec3f> colour;            // per unknown: the vertex's colour in that chart
  std::vector<cv::Vec3f> correction;        // per unknown
  double seam_rms_before = 0, seam_rms_after = 0;
};

Levelling SetUpLevelling(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                         const std::vector<Chart>& charts,
                         const std::vector<std::vector<Eigen::Vector2f>>& projections) {
  Levelling l;
  l.unknown.resize(mesh.vertices.size());
  for (size_t ci = 0; ci < charts.size(); ++ci) {
    const Chart& c = charts[ci];
    if (c.view < 0) continue;
    for (int f : c.faces)
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.faces[f][k];
        if (l.unknown[v].emplace(static_cast<int>(ci), static_cast<int>(l.colour.size())).second)
          l.colour.push_back(VertexColour(views[c.view].image, projections[c.view][v]));
      }
  }
  l.correction.assign(l.colour.size(), cv::Vec3f(0, 0, 0));
  return l;
}

double SeamRms(const Levelling& l) {
  double sum = 0;
  long n = 0;
  for (const auto& charts : l.unknown)
    for (auto a = charts.begin(); a != charts.end(); ++a)
      for (auto b = std::next(a); b != charts.end(); ++b) {
        const cv::Vec3f d = (l.colour[a->second] + l.correction[a->second]) -
                            (l.colour[b->second] + l.correction[b->second]);
        sum += d.dot(d);
        n += 3;
      }
  return n ? std::sqrt(sum / n) : 0;
}

// Least squares: seams g_a - g_b = f_b - f_a, in-chart edges g_u - g_w = 0 (weight
// level_smoothness), and 1e-6 g = 0 to fix the common offset. The seam equations are robust
// (Huber, iteratively reweighted): a seam vertex whose colours disagree by much more than
// kSeamHuber after levelling is a geometry error (the vertex projects onto different surface
// points in the two photos), not an exposure difference, and must not shift whole charts.
constexpr double kSeamHuber = 8;  // grey levels
constexpr int kSeamIterations = 5;

void SolveLevelling(const TriangleMesh& mesh, const std::vector<Chart>& charts, double smoothness,
                    Levelling* l) {
  const int n = static_cast<int>(l->colour.size());
  std::vector<Eigen::Triplet<double>> fixed;
  auto pair = [](std::vector<Eigen::Triplet<double>>* t, int i, int j, double w) {
    t->emplace_back(i, i, w);
    t->emplace_back(j, j, w);
    t->emplace_back(i, j, -w);
    t->emplace_back(j, i, -w);
  };
  for (size_t ci = 0; ci < charts.size(); ++ci) {
    if (charts[ci].view < 0) continue;
    for (int f : charts[ci].faces)
      for (int k = 0; k < 3; ++k) {
        const int u = mesh.faces[f][k], w = mesh.faces[f][(k + 1) % 3];
        pair(&fixed, l->unknown[u].at(static_cast<int>(ci)), l->unknown[w].at(static_cast<int>(ci)),
             0.5 * smoothness);  // each interior edge is seen from both faces
      }
  }
  for (int i = 0; i < n; ++i) fixed.emplace_back(i, i, 1e-6);
  std::vector<std::pair<int, int>> seams;
  for (const auto& cs : l->unknown)
    for (auto a = cs.begin(); a != cs.end(); ++a)
      for (auto b = std::next(a); b != cs.end(); ++b) seams.emplace_back(a->second, b->second);
  std::vector<double> weight(seams.size(), 1.0);
  for (int iteration = 0; iteration < kSeamIterations; ++iteration) {
    std::vector<Eigen::Triplet<double>> t = fixed;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, 3);
    for (size_t e = 0; e < seams.size(); ++e) {
      const auto [ia, ib] = seams[e];
      pair(&t, ia, ib, weight[e]);
      const cv::Vec3f d = l->colour[ib] - l->colour[ia];
      for (int ch = 0; ch < 3; ++ch) {
        rhs(ia, ch) += weight[e] * d[ch];
        rhs(ib, ch) -= weight[e] * d[ch];
      }
    }
    Eigen::SparseMatrix<double> a(n, n);
    a.setFromTriplets(t.begin(), t.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
    if (solver.info() != Eigen::Success)
      throw Error("texture: seam levelling failed", "the sparse factorisation did not succeed",
                  "set texture.level_seams=false");
    const Eigen::MatrixXd g = solver.solve(rhs);
    for (int i = 0; i < n; ++i) l->correction[i] = cv::Vec3f(g(i, 0), g(i, 1), g(i, 2));
    for (size_t e = 0; e < seams.size(); ++e) {
      const auto [ia, ib] = seams[e];
      const double r =
          cv::norm((l->colour[ia] + l->correction[ia]) - (l->colour[ib] + l->correction[ib])) /
          std::sqrt(3.0);
      weight[e] = r <= kSeamHuber ? 1.0 : kSeamHuber / r;
    }
  }
}

// Values given at a chart's face corners, interpolated over its triangles in the atlas
// (barycentric) and grown into the texels around them (each pass: the mean of the known
// 8-neighbours); texels still unknown get the mean of the corner values. CV_32FC3, c.size.
template <class CornerValue>
cv::Mat InterpolateOverChart(const Chart& c,
                             const std::vector<std::array<Eigen::Vector2f, 3>>& face_texels,
                             int grow_passes, CornerValue&& corner_value) {
  cv::Mat values(c.size, CV_32FC3, cv::Scalar::all(0));
  cv::Mat known(c.size, CV_8UC1, cv::Scalar(0));
  cv::Vec3d mean(0, 0, 0);
  int count = 0;
  for (int f : c.faces) {
    std::array<cv::Vec3f, 3> g;
    std::array<Eigen::Vector2f, 3> p;
    for (int k = 0; k < 3; ++k) {
      g[k] = corner_value(f, k);
      p[k] = face_texels[f][k] - Eigen::Vector2f(c.position.x, c.position.y);
      mean += cv::Vec3d(g[k]);
      ++count;
    }
    RasteriseTriangle(p, c.size.width, c.size.height,
                      [&](int x, int y, float b0, float b1, float b2) {
                        values.at<cv::Vec3f>(y, x) = g[0] * b0 + g[1] * b1 + g[2] * b2;
                        known.at<uint8_t>(y, x) = 1;
                      });
    // Triangles thinner than a texel: their corners' texels.
    for (int k = 0; k < 3; ++k) {
      const int x = std::clamp(static_cast<int>(p[k].x()), 0, c.size.width - 1);
      const int y = std::clamp(static_cast<int>(p[k].y()), 0, c.size.height - 1);
      if (!known.at<uint8_t>(y, x)) {
        values.at<cv::Vec3f>(y, x) = g[k];
        known.at<uint8_t>(y, x) = 1;
      }
    }
  }
  for (int pass = 0; pass < grow_passes; ++pass) {
    cv::Mat next_known = known.clone();
    int grown = 0;
    for (int y = 0; y < c.size.height; ++y)
      for (int x = 0; x < c.size.width; ++x) {
        if (known.at<uint8_t>(y, x)) continue;
        cv::Vec3f sum(0, 0, 0);
        int n = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= c.size.width || yy >= c.size.height) continue;
            if (known.at<uint8_t>(yy, xx)) {
              sum += values.at<cv::Vec3f>(yy, xx);
              ++n;
            }
          }
        if (n) {
          values.at<cv::Vec3f>(y, x) = sum / n;
          next_known.at<uint8_t>(y, x) = 1;
          ++grown;
        }
      }
    known = next_known;
    if (grown == 0) break;
  }
  const cv::Vec3f fallback = count ? cv::Vec3f(mean / count) : cv::Vec3f(0, 0, 0);
  values.setTo(cv::Scalar(fallback[0], fallback[1], fallback[2]), known == 0);
  return values;
}

// Adds the levelling corrections, interpolated over the chart's faces textured by its layout
// view's photo (and grown around them), to its texels.
void ApplyCorrection(const TriangleMesh& mesh, const Chart& c, const std::vector<int>& labels,
                     const std::vector<int>& segment_of,
                     const std::vector<std::array<Eigen::Vector2f, 3>>& face_texels,
                     const Levelling& l, int grow_passes, cv::Mat* atlas) {
  Chart own = c;
  own.faces.clear();
  for (int f : c.faces)
    if (labels[f] == c.view) own.faces.push_back(f);
  if (own.faces.empty()) return;
  const cv::Mat corr = InterpolateOverChart(own, face_texels, grow_passes, [&](int f, int k) {
    return l.correction[l.unknown[mesh.faces[f][k]].at(segment_of[f])];
  });
  cv::Mat dst = (*atlas)(cv::Rect(c.position, c.size));
  for (int y = 0; y < c.size.height; ++y)
    for (int x = 0; x < c.size.width; ++x) {
      const cv::Vec3f g = corr.at<cv::Vec3f>(y, x);
      cv::Vec3b& px = dst.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) px[ch] = cv::saturate_cast<uint8_t>(px[ch] + g[ch]);
    }
}

// Vertex colours (levelled) of the seen vertices, harmonic interpolation for the others.
// The border of the seen region is where a mesh that is a little too large takes the colour of
// what lies beside the hand (the table): a seen vertex next to an unseen one whose colour is an
// outlier among the seen vertices' (farther than max(kSourceOutlierLevels, 3 MADs) from their
// median) is not a source of the diffusion (the unseen region would get blotches of it); nor,
// then, such a vertex next to it (3 rings).
constexpr float kSourceOutlierLevels = 40;

std::vector<cv::Vec3f> DiffuseVertexColours(const MeshAdjacency& adjacency, const Levelling& l) {
  const int nv = static_cast<int>(l.unknown.size());
  std::vector<cv::Vec3f> colour(nv, cv::Vec3f(0, 0, 0));
  std::vector<bool> known(nv, false);
  for (int v = 0; v < nv; ++v) {
    if (l.unknown[v].empty()) continue;
    for (const auto& [chart, i] : l.unknown[v]) colour[v] += l.colour[i] + l.correction[i];
    colour[v] /= static_cast<float>(l.unknown[v].size());
    known[v] = true;
  }
  std::vector<float> channel[3], distance;
  for (int v = 0; v < nv; ++v)
    if (known[v])
      for (int ch = 0; ch < 3; ++ch) channel[ch].push_back(colour[v][ch]);
  if (!channel[0].empty()) {
    cv::Vec3f median;
    for (int ch = 0; ch < 3; ++ch) {
      auto mid = channel[ch].begin() + channel[ch].size() / 2;
      std::nth_element(channel[ch].begin(), mid, channel[ch].end());
      median[ch] = *mid;
    }
    for (int v = 0; v < nv; ++v)
      if (known[v]) distance.push_back(static_cast<float>(cv::norm(colour[v] - median)));
    auto mid = distance.begin() + distance.size() / 2;
    std::nth_element(distance.begin(), mid, distance.end());
    const float limit = std::max(kSourceOutlierLevels, 3 * 1.4826f * *mid);
    for (int ring = 0; ring < 3; ++ring) {  // a few rings in from the border
      std::vector<bool> dropped(nv, false);
      for (int v = 0; v < nv; ++v) {
        if (!known[v] || cv::norm(colour[v] - median) <= limit) continue;
        for (int u : adjacency.vertex_neighbours[v]) dropped[v] = dropped[v] || !known[u];
      }
      for (int v = 0; v < nv; ++v)
        if (dropped[v]) known[v] = false;
    }
  }
  std::vector<int> free_index(nv, -1);
  cv::Vec3d mean(0, 0, 0);
  int num_known = 0, num_free = 0;
  for (int v = 0; v < nv; ++v) {
    if (!known[v]) {
      free_index[v] = num_free++;
      continue;
    }
    mean += cv::Vec3d(colour[v]);
    ++num_known;
  }
  if (num_free == 0) return colour;
  HR_CHECK(num_known > 0, "no seen vertex");
  mean /= static_cast<double>(num_known);
  // (L_ff + eps I) x_f = -L_fk x_k + eps mean: eps keeps components without a seen vertex solvable.
  const double eps = 1e-6;
  std::vector<Eigen::Triplet<double>> t;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(num_free, 3);
  for (int v = 0; v < nv; ++v) {
    const int i = free_index[v];
    if (i < 0) continue;
    t.emplace_back(i, i, static_cast<double>(adjacency.vertex_neighbours[v].size()) + eps);
    for (int ch = 0; ch < 3; ++ch) rhs(i, ch) += eps * mean[ch];
    for (int u : adjacency.vertex_neighbours[v]) {
      if (free_index[u] >= 0) {
        t.emplace_back(i, free_index[u], -1.0);
      } else {
        for (int ch = 0; ch < 3; ++ch) rhs(i, ch) += colour[u][ch];
      }
    }
  }
  Eigen::SparseMatrix<double> a(num_free, num_free);
  a.setFromTriplets(t.begin(), t.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
  HR_CHECK(solver.info() == Eigen::Success, "diffusion system not positive definite");
  const Eigen::MatrixXd x = solver.solve(rhs);
  for (int v = 0; v < nv; ++v)
    if (free_index[v] >= 0)
      colour[v] = cv::Vec3f(x(free_index[v], 0), x(free_index[v], 1), x(free_index[v], 2));
  return colour;
}

// A face near a seam: its colour is a blend of views, with weights per corner.
struct FaceBlend {
  std::vector<std::pair<int, std::array<float, 3>>> views;  // empty: the face's own view only
};

// Local seam blending: per vertex, the share of each view among the labels of the faces around
// it, smoothed over rings - 1 more vertex rings; a face whose corners see other views than its
// own blends those of them it is a candidate of (visible, photo-consistent) by the barycentric
// interpolation of its corners' weights. Colours then change continuously across a seam,
// within about `rings` faces of it, instead of jumping.
std::vector<FaceBlend> ComputeSeamBlends(const TriangleMesh& mesh, const MeshAdjacency& adjacency,
                                         const std::vector<int>& labels,
                                         const Candidates& candidates, int rings) {
  const size_t nf = labels.size(), nv = mesh.vertices.size();
  std::vector<FaceBlend> blends(nf);
  if (rings <= 0) return blends;
  using Weights = std::vector<std::pair<int, float>>;  // view -> weight
  auto add = [](Weights* w, int view, float amount) {
    for (auto& [v, a] : *w)
      if (v == view) {
        a += amount;
        return;
      }
    w->emplace_back(view, amount);
  };
  std::vector<Weights> weights(nv);
  for (size_t f = 0; f < nf; ++f)
    if (labels[f] >= 0)
      for (int k = 0; k < 3; ++k) add(&weights[mesh.faces[f][k]], labels[f], 1);
  auto normalise = [](Weights* w) {
    float sum = 0;
    for (const auto& [v, a] : *w) sum += a;
    for (auto& [v, a] : *w) a /= sum;
  };
  for (Weights& w : weights)
    if (!w.empty()) normalise(&w);
  for (int ring = 1; ring < rings; ++ring) {
    std::vector<Weights> next = weights;
    for (size_t v = 0; v < nv; ++v) {
      bool mixed = weights[v].size() > 1;
      for (int u : adjacency.vertex_neighbours[v]) mixed |= weights[u].size() > 1;
      if (!mixed || weights[v].empty()) continue;
      for (int u : adjacency.vertex_neighbours[v])
        for (const auto& [view, a] : weights[u]) add(&next[v], view, a);
      normalise(&next[v]);
    }
    weights = std::move(next);
  }
  for (size_t f = 0; f < nf; ++f) {
    if (labels[f] < 0) continue;
    bool mixed = false;
    for (int k = 0; k < 3; ++k) mixed |= weights[mesh.faces[f][k]].size() > 1;
    if (!mixed) continue;
    FaceBlend& blend = blends[f];
    auto slot = [&](int view) -> std::array<float, 3>& {
      for (auto& [v, w] : blend.views)
        if (v == view) return w;
      blend.views.emplace_back(view, std::array<float, 3>{0, 0, 0});
      return blend.views.back().second;
    };
    slot(labels[f]);
    for (int k = 0; k < 3; ++k) {
      float kept = 0;
      for (const auto& [view, a] : weights[mesh.faces[f][k]]) {
        const bool visible = view == labels[f] ||
                             std::any_of(candidates[f].begin(), candidates[f].end(),
                                         [&](const FaceCandidate& c) { return c.view == view; });
        if (visible) {
          slot(view)[k] += a;
          kept += a;
        }
      }
      if (kept <= 0) {
        slot(labels[f])[k] = 1;
        kept = 1;
      }
      for (auto& [v, w] : blend.views) w[k] /= kept;
    }
    if (blend.views.size() == 1) blend.views.clear();
  }
  return blends;
}

// The texels of a chart's faces whose colour is not its layout view's photo: a face another view
// textures is resampled from that view (its projection there, barycentric per texel; plus its
// levelling correction), a face no view sees gets the diffused vertex colours. They are then
// grown into the texels around them that are nearer to them than to the photo's faces (bilinear
// lookups and mip-maps near their edges see their colours, not the photo's other surface).
void PaintForeignFaces(const TriangleMesh& mesh, const Chart& c, const std::vector<int>& labels,
                       const std::vector<FaceBlend>& blends, const std::vector<int>& segment_of,
                       const std::vector<TextureView>& views,
                       const std::vector<std::vector<Eigen::Vector2f>>& projections,
                       const std::vector<std::array<Eigen::Vector2f, 3>>& face_texels,
                       const Levelling* levelling, const std::vector<cv::Vec3f>& vertex_colour,
                       int grow_passes, cv::Mat* atlas) {
  cv::Mat dst = (*atlas)(cv::Rect(c.position, c.size));
  cv::Mat owner(c.size, CV_8UC1, cv::Scalar(0));  // 1: the photo's face, 2: painted
  bool any_foreign = false;
  for (int f : c.faces) {
    std::array<Eigen::Vector2f, 3> p;
    for (int k = 0; k < 3; ++k)
      p[k] = face_texels[f][k] - Eigen::Vector2f(c.position.x, c.position.y);
    const int source = labels[f];
    const FaceBlend& blend = blends[f];
    if (source >= 0 && source == c.view && blend.views.empty()) {
      RasteriseTriangle(p, c.size.width, c.size.height,
                        [&](int x, int y, float, float, float) { owner.at<uint8_t>(y, x) = 1; });
      continue;
    }
    any_foreign = true;
    std::array<cv::Vec3f, 3> corner_colour, correction;
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.faces[f][k];
      corner_colour[k] = vertex_colour[v];
      correction[k] = levelling && source >= 0
                          ? levelling->correction[levelling->unknown[v].at(segment_of[f])]
                          : cv::Vec3f(0, 0, 0);
    }
    auto sample = [&](int view, float b0, float b1, float b2) {
      const Eigen::Vector2f at = b0 * projections[view][mesh.faces[f][0]] +
                                 b1 * projections[view][mesh.faces[f][1]] +
                                 b2 * projections[view][mesh.faces[f][2]];
      return SampleBilinear(views[view].image, at.x(), at.y());
    };
    auto colour_at = [&](float b0, float b1, float b2) -> cv::Vec3f {
      if (source < 0) return corner_colour[0] * b0 + corner_colour[1] * b1 + corner_colour[2] * b2;
      const cv::Vec3f level = correction[0] * b0 + correction[1] * b1 + correction[2] * b2;
      if (blend.views.empty()) return sample(source, b0, b1, b2) + level;
      cv::Vec3f sum(0, 0, 0);
      float total = 0;
      for (const auto& [view, w] : blend.views) {
        const float weight = w[0] * b0 + w[1] * b1 + w[2] * b2;
        if (weight <= 1e-4f) continue;
        sum += weight * sample(view, b0, b1, b2);
        total += weight;
      }
      return sum / std::max(total, 1e-6f) + level;
    };
    auto paint = [&](int x, int y, const cv::Vec3f& colour) {
      dst.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(colour[0]), cv::saturate_cast<uint8_t>(colour[1]),
                    cv::saturate_cast<uint8_t>(colour[2]));
      owner.at<uint8_t>(y, x) = 2;
    };
    RasteriseTriangle(
        p, c.size.width, c.size.height,
        [&](int x, int y, float b0, float b1, float b2) { paint(x, y, colour_at(b0, b1, b2)); });
    for (int k = 0; k < 3; ++k) {  // triangles thinner than a texel: their corners' texels
      const int x = std::clamp(static_cast<int>(p[k].x()), 0, c.size.width - 1);
      const int y = std::clamp(static_cast<int>(p[k].y()), 0, c.size.height - 1);
      if (!owner.at<uint8_t>(y, x)) paint(x, y, colour_at(k == 0, k == 1, k == 2));
    }
  }
  if (!any_foreign) return;
  // Grow both kinds together, one ring of texels per pass; only painted texels spread colour.
  for (int pass = 0; pass < grow_passes; ++pass) {
    cv::Mat next = owner.clone();
    int grown = 0;
    for (int y = 0; y < c.size.height; ++y)
      for (int x = 0; x < c.size.width; ++x) {
        if (owner.at<uint8_t>(y, x)) continue;
        cv::Vec3f sum(0, 0, 0);
        int painted = 0;
        bool photo = false;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= c.size.width || yy >= c.size.height) continue;
            const uint8_t o = owner.at<uint8_t>(yy, xx);
            photo |= o == 1;
            if (o == 2) {
              sum += cv::Vec3f(dst.at<cv::Vec3b>(yy, xx));
              ++painted;
            }
          }
        if (photo) {
          next.at<uint8_t>(y, x) = 1;
          ++grown;
        } else if (painted) {
          const cv::Vec3f m = sum / painted;
          dst.at<cv::Vec3b>(y, x) =
              cv::Vec3b(cv::saturate_cast<uint8_t>(m[0]), cv::saturate_cast<uint8_t>(m[1]),
                        cv::saturate_cast<uint8_t>(m[2]));
          next.at<uint8_t>(y, x) = 2;
          ++grown;
        }
      }
    owner = next;
    if (grown == 0) break;
  }
  if (c.view < 0) {  // a plane chart has no photo under it: the rest gets the painted mean
    const cv::Scalar mean = cv::mean(dst, owner == 2);
    dst.setTo(mean, owner == 0);
  }
}

}  // namespace

TextureResult BuildAtlas(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                         const std::vector<int>& labels, const Candidates& candidates,
                         const MeshAdjacency& adjacency,
                         const std::vector<std::vector<Eigen::Vector2f>>& projections,
                         const TextureOptions& options) {
  TextureResult result;
  const size_t nf = mesh.faces.size();
  // Segments (one colour source each, for the levelling) and the UV charts built from them.
  const std::vector<Chart> segments = FindSegments(mesh, labels, adjacency, projections);
  std::vector<int> segment_of(nf, -1);
  for (size_t si = 0; si < segments.size(); ++si)
    for (int f : segments[si].faces) segment_of[f] = static_cast<int>(si);
  std::vector<Chart> charts = segments;
  const int absorbed = AbsorbSmallCharts(mesh, labels, adjacency, views, projections,
                                         options.min_chart_faces, &charts);
  std::array<int, 5> by_size = {0, 0, 0, 0, 0};  // 1, 2-4, 5-16, 17-64, more faces
  for (const Chart& c : charts) {
    const size_t n = c.faces.size();
    ++by_size[n <= 1 ? 0 : n <= 4 ? 1 : n <= 16 ? 2 : n <= 64 ? 3 : 4];
  }
  spdlog::debug(
      "texture: {} segments, {} faces of small ones joined other charts: {} charts ({} of 1 "
      "face, {} of 2-4, {} of 5-16, {} of 17-64, {} larger)",
      segments.size(), absorbed, charts.size(), by_size[0], by_size[1], by_size[2], by_size[3],
      by_size[4]);
  SetChartRois(mesh, views, projections, options.padding_px, &charts);
  const auto [side, scale] = PackAtlas(options, &charts);
  result.summary.atlas_size = side;
  result.summary.texel_scale = scale;

  // Corner positions in atlas texels, and the photo texels of every chart.
  std::vector<std::array<Eigen::Vector2f, 3>> face_texels(nf);
  cv::Mat atlas(side, side, CV_8UC3, cv::Scalar::all(0));
  cv::Mat used(side, side, CV_8UC1, cv::Scalar(0));
  double covered = 0;
  for (const Chart& c : charts) {
    covered += double(c.size.area());
    used(cv::Rect(c.position, c.size)).setTo(255);
    if (c.view >= 0) CopyChart(c, views[c.view].image, scale, &atlas);
    for (int f : c.faces)
      for (int k = 0; k < 3; ++k)
        face_texels[f][k] =
            AtlasPoint(c, scale, ChartPixel(mesh, c, projections, mesh.faces[f][k]));
  }
  result.summary.atlas_fill = covered / (double(side) * side);
  result.summary.num_charts = static_cast<int>(charts.size());

  // Seam levelling, over the segments.
  Levelling levelling = SetUpLevelling(mesh, views, segments, projections);
  result.summary.seam_rms_before = SeamRms(levelling);
  const bool level = options.level_seams && !levelling.colour.empty();
  if (level) {
    SolveLevelling(mesh, segments, options.level_smoothness, &levelling);
    for (const Chart& c : charts)
      if (c.view >= 0)
        ApplyCorrection(mesh, c, labels, segment_of, face_texels, levelling, options.padding_px + 2,
                        &atlas);
  }
  result.summary.seam_rms_after = SeamRms(levelling);

  // Faces not textured by their chart's photo, then the empty texels.
  const std::vector<cv::Vec3f> vertex_colour = DiffuseVertexColours(adjacency, levelling);
  cv::Vec3d mean(0, 0, 0);
  for (const cv::Vec3f& c : vertex_colour) mean += cv::Vec3d(c);
  mean /= static_cast<double>(std::max<size_t>(1, vertex_colour.size()));
  atlas.setTo(cv::Scalar(mean[0], mean[1], mean[2]), ~used);
  const std::vector<FaceBlend> blends =
      ComputeSeamBlends(mesh, adjacency, labels, candidates, options.seam_blend_rings);
  for (const Chart& c : charts) {
    PaintForeignFaces(mesh, c, labels, blends, segment_of, views, projections, face_texels,
                      level ? &levelling : nullptr, vertex_colour, options.padding_px + 2, &atlas);
    if (c.view < 0) ++result.summary.num_unseen_charts;
  }
  result.summary.num_unseen_faces = static_cast<int>(std::count(labels.begin(), labels.end(), -1));

  result.corner_uvs.reserve(3 * nf);
  for (size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) result.corner_uvs.push_back(face_texels[f][k] / side);
  result.atlas = atlas;
  return result;
}

}  // namespace handrig::texture_internal
