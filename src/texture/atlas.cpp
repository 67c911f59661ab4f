// Charts, atlas packing, seam levelling and the colours of unseen faces (texture.h 5-7).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "internal.h"

namespace handrig::texture_internal {

namespace {

constexpr int kGap = 1;          // empty texels between packed rectangles
constexpr int kUnseenPatch = 6;  // side of the patch of a face no view sees, texels

struct Chart {
  int view = -1;  // -1: a face no view sees (one face, flat patch)
  std::vector<int> faces;
  cv::Rect roi;        // in the view's image (view >= 0)
  cv::Size size;       // in the atlas, texels
  cv::Point position;  // top-left in the atlas
};

// Edge-connected faces with the same view; each unseen face alone.
std::vector<Chart> FindCharts(const std::vector<int>& labels, const MeshAdjacency& adjacency) {
  const int nf = static_cast<int>(labels.size());
  std::vector<int> chart_of(nf, -1);
  std::vector<Chart> charts;
  for (int seed = 0; seed < nf; ++seed) {
    if (chart_of[seed] >= 0) continue;
    Chart chart;
    chart.view = labels[seed];
    chart_of[seed] = static_cast<int>(charts.size());
    chart.faces.push_back(seed);
    for (size_t i = 0; i < chart.faces.size() && chart.view >= 0; ++i)
      for (int n : adjacency.face_neighbours[chart.faces[i]])
        if (n >= 0 && chart_of[n] < 0 && labels[n] == chart.view) {
          chart_of[n] = chart_of[seed];
          chart.faces.push_back(n);
        }
    charts.push_back(std::move(chart));
  }
  return charts;
}

void SetChartRois(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                  const std::vector<std::vector<Eigen::Vector2f>>& projections, int padding,
                  std::vector<Chart>* charts) {
  for (Chart& chart : *charts) {
    if (chart.view < 0) continue;
    float lo_x = 1e30f, lo_y = 1e30f, hi_x = -1e30f, hi_y = -1e30f;
    for (int f : chart.faces)
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2f& p = projections[chart.view][mesh.faces[f][k]];
        lo_x = std::min(lo_x, p.x());
        lo_y = std::min(lo_y, p.y());
        hi_x = std::max(hi_x, p.x());
        hi_y = std::max(hi_y, p.y());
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
    chart.size = chart.view < 0
                     ? cv::Size(kUnseenPatch, kUnseenPatch)
                     : cv::Size(std::max(1, static_cast<int>(std::ceil(chart.roi.width * scale))),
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
  if (scale < 1) cv::GaussianBlur(src, src, {0, 0}, 0.5 / scale);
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

// Interpolates the corrections of a chart's vertices over its triangles in the atlas, grows them
// into the padding, and adds them to the chart's texels.
void ApplyCorrection(const TriangleMesh& mesh, const Chart& c, int chart_index,
                     const std::vector<std::array<Eigen::Vector2f, 3>>& face_texels,
                     const Levelling& l, int grow_passes, cv::Mat* atlas) {
  cv::Mat corr(c.size, CV_32FC3, cv::Scalar::all(0));
  cv::Mat known(c.size, CV_8UC1, cv::Scalar(0));
  cv::Vec3d mean(0, 0, 0);
  int count = 0;
  for (int f : c.faces) {
    std::array<cv::Vec3f, 3> g;
    std::array<Eigen::Vector2f, 3> p;
    for (int k = 0; k < 3; ++k) {
      g[k] = l.correction[l.unknown[mesh.faces[f][k]].at(chart_index)];
      p[k] = face_texels[f][k] - Eigen::Vector2f(c.position.x, c.position.y);
      mean += cv::Vec3d(g[k]);
      ++count;
    }
    RasteriseTriangle(p, c.size.width, c.size.height,
                      [&](int x, int y, float b0, float b1, float b2) {
                        corr.at<cv::Vec3f>(y, x) = g[0] * b0 + g[1] * b1 + g[2] * b2;
                        known.at<uint8_t>(y, x) = 1;
                      });
    // Triangles thinner than a texel: their corners' texels.
    for (int k = 0; k < 3; ++k) {
      const int x = std::clamp(static_cast<int>(p[k].x()), 0, c.size.width - 1);
      const int y = std::clamp(static_cast<int>(p[k].y()), 0, c.size.height - 1);
      if (!known.at<uint8_t>(y, x)) {
        corr.at<cv::Vec3f>(y, x) = g[k];
        known.at<uint8_t>(y, x) = 1;
      }
    }
  }
  // Grow into the texels around the triangles (each pass: the mean of known 8-neighbours).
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
              sum += corr.at<cv::Vec3f>(yy, xx);
              ++n;
            }
          }
        if (n) {
          corr.at<cv::Vec3f>(y, x) = sum / n;
          next_known.at<uint8_t>(y, x) = 1;
          ++grown;
        }
      }
    known = next_known;
    if (grown == 0) break;
  }
  const cv::Vec3f fallback = count ? cv::Vec3f(mean / count) : cv::Vec3f(0, 0, 0);
  cv::Mat dst = (*atlas)(cv::Rect(c.position, c.size));
  for (int y = 0; y < c.size.height; ++y)
    for (int x = 0; x < c.size.width; ++x) {
      const cv::Vec3f g = known.at<uint8_t>(y, x) ? corr.at<cv::Vec3f>(y, x) : fallback;
      cv::Vec3b& px = dst.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) px[ch] = cv::saturate_cast<uint8_t>(px[ch] + g[ch]);
    }
}

// Vertex colours (levelled) of the seen vertices, harmonic interpolation for the others.
std::vector<cv::Vec3f> DiffuseVertexColours(const MeshAdjacency& adjacency, const Levelling& l) {
  const int nv = static_cast<int>(l.unknown.size());
  std::vector<cv::Vec3f> colour(nv, cv::Vec3f(0, 0, 0));
  std::vector<int> free_index(nv, -1);
  cv::Vec3d mean(0, 0, 0);
  int num_known = 0, num_free = 0;
  for (int v = 0; v < nv; ++v) {
    if (l.unknown[v].empty()) {
      free_index[v] = num_free++;
      continue;
    }
    for (const auto& [chart, i] : l.unknown[v]) colour[v] += l.colour[i] + l.correction[i];
    colour[v] /= static_cast<float>(l.unknown[v].size());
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

// A face no view sees: a small patch shaded by its corners' colours (barycentric, clamped).
void PaintUnseenPatch(const Chart& c, const std::array<cv::Vec3f, 3>& corner_colour,
                      const std::array<Eigen::Vector2f, 3>& uv_texels, cv::Mat* atlas) {
  const Eigen::Vector2f a = uv_texels[0], b = uv_texels[1], d = uv_texels[2];
  const float area = (b - a).x() * (d - a).y() - (b - a).y() * (d - a).x();
  for (int y = 0; y < c.size.height; ++y)
    for (int x = 0; x < c.size.width; ++x) {
      const Eigen::Vector2f q(c.position.x + x + 0.5f, c.position.y + y + 0.5f);
      auto edge = [&](const Eigen::Vector2f& p0, const Eigen::Vector2f& p1) {
        return std::max(0.0f, ((p1 - p0).x() * (q - p0).y() - (p1 - p0).y() * (q - p0).x()) / area);
      };
      const float w0 = edge(b, d), w1 = edge(d, a), w2 = edge(a, b), sum = w0 + w1 + w2;
      const cv::Vec3f col =
          (corner_colour[0] * w0 + corner_colour[1] * w1 + corner_colour[2] * w2) / sum;
      atlas->at<cv::Vec3b>(c.position.y + y, c.position.x + x) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(col[0]), cv::saturate_cast<uint8_t>(col[1]),
                    cv::saturate_cast<uint8_t>(col[2]));
    }
}

}  // namespace

TextureResult BuildAtlas(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                         const std::vector<int>& labels, const MeshAdjacency& adjacency,
                         const std::vector<std::vector<Eigen::Vector2f>>& projections,
                         const TextureOptions& options) {
  TextureResult result;
  std::vector<Chart> charts = FindCharts(labels, adjacency);
  SetChartRois(mesh, views, projections, options.padding_px, &charts);
  const auto [side, scale] = PackAtlas(options, &charts);
  result.summary.atlas_size = side;
  result.summary.texel_scale = scale;

  // Corner positions in atlas texels, and the photo texels of every chart.
  const size_t nf = mesh.faces.size();
  std::vector<std::array<Eigen::Vector2f, 3>> face_texels(nf);
  cv::Mat atlas(side, side, CV_8UC3, cv::Scalar::all(0));
  cv::Mat used(side, side, CV_8UC1, cv::Scalar(0));
  double covered = 0;
  for (const Chart& c : charts) {
    covered += double(c.size.area());
    used(cv::Rect(c.position, c.size)).setTo(255);
    if (c.view < 0) {
      const Eigen::Vector2f o(c.position.x, c.position.y);
      face_texels[c.faces[0]] = {o + Eigen::Vector2f(1, 1),
                                 o + Eigen::Vector2f(kUnseenPatch - 1, 1),
                                 o + Eigen::Vector2f(1, kUnseenPatch - 1)};
      continue;
    }
    CopyChart(c, views[c.view].image, scale, &atlas);
    for (int f : c.faces)
      for (int k = 0; k < 3; ++k)
        face_texels[f][k] = AtlasPoint(c, scale, projections[c.view][mesh.faces[f][k]]);
  }
  result.summary.atlas_fill = covered / (double(side) * side);
  result.summary.num_charts = static_cast<int>(charts.size());

  // Seam levelling.
  Levelling levelling = SetUpLevelling(mesh, views, charts, projections);
  result.summary.seam_rms_before = SeamRms(levelling);
  if (options.level_seams && !levelling.colour.empty()) {
    SolveLevelling(mesh, charts, options.level_smoothness, &levelling);
    for (size_t ci = 0; ci < charts.size(); ++ci)
      if (charts[ci].view >= 0)
        ApplyCorrection(mesh, charts[ci], static_cast<int>(ci), face_texels, levelling,
                        options.padding_px + 2, &atlas);
  }
  result.summary.seam_rms_after = SeamRms(levelling);

  // Unseen faces, then the empty texels.
  const std::vector<cv::Vec3f> vertex_colour = DiffuseVertexColours(adjacency, levelling);
  cv::Vec3d mean(0, 0, 0);
  for (const cv::Vec3f& c : vertex_colour) mean += cv::Vec3d(c);
  mean /= static_cast<double>(std::max<size_t>(1, vertex_colour.size()));
  atlas.setTo(cv::Scalar(mean[0], mean[1], mean[2]), ~used);
  for (const Chart& c : charts) {
    if (c.view >= 0) continue;
    const int f = c.faces[0];
    PaintUnseenPatch(c,
                     {vertex_colour[mesh.faces[f][0]], vertex_colour[mesh.faces[f][1]],
                      vertex_colour[mesh.faces[f][2]]},
                     face_texels[f], &atlas);
    ++result.summary.num_unseen_faces;
  }

  result.corner_uvs.reserve(3 * nf);
  for (size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) result.corner_uvs.push_back(face_texels[f][k] / side);
  result.atlas = atlas;
  return result;
}

}  // namespace handrig::texture_internal
