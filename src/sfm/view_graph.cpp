// Relative poses from COLMAP's two-view geometries, and the filters of the view graph.
#include "handrig/sfm/view_graph.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <set>

#include "handrig/core/threads.h"
#include "handrig/geometry/camera.h"

namespace handrig {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Eigen::Matrix3d Intrinsics(const Camera& camera) {
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k(0, 0) = FocalLengthX(camera);
  k(1, 1) = FocalLengthY(camera);
  k.block<2, 1>(0, 2) = PrincipalPoint(camera);
  return k;
}

// Squared Sampson distance of a normalised correspondence to the epipolar geometry E.
double SampsonSquared(const Eigen::Matrix3d& e, const Eigen::Vector3d& x1,
                      const Eigen::Vector3d& x2) {
  const Eigen::Vector3d ex1 = e * x1;
  const Eigen::Vector3d etx2 = e.transpose() * x2;
  const double num = x2.dot(ex1);
  const double den = ex1.head<2>().squaredNorm() + etx2.head<2>().squaredNorm();
  return den > 0 ? num * num / den : std::numeric_limits<double>::infinity();
}

// Depths of the point triangulated (midpoint method) from the rays x1 in camera 1 and x2 in camera
// 2, where x2 ~ R x1 + t. False when the rays are parallel.
bool TriangulateDepths(const Eigen::Matrix3d& r, const Eigen::Vector3d& t,
                       const Eigen::Vector3d& x1, const Eigen::Vector3d& x2, double* depth1,
                       double* depth2) {
  // d1 * R x1 + t = d2 * x2  ->  [R x1, -x2] [d1 d2]^T = -t, least squares.
  Eigen::Matrix<double, 3, 2> a;
  a.col(0) = r * x1;
  a.col(1) = -x2;
  const Eigen::Matrix2d ata = a.transpose() * a;
  if (std::abs(ata.determinant()) < 1e-12) return false;
  const Eigen::Vector2d d = ata.ldlt().solve(-a.transpose() * t);
  *depth1 = d(0);
  *depth2 = d(1);
  return true;
}

struct Correspondences {
  std::vector<Eigen::Vector3d> x1, x2;  // normalised, homogeneous (x, y, 1)
  std::vector<std::pair<uint32_t, uint32_t>> matches;
};

struct PoseHypothesis {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  std::vector<int> inliers;  // indices into Correspondences
};

std::vector<int> CheiralInliers(const Correspondences& c, const Eigen::Matrix3d& r,
                                const Eigen::Vector3d& t, double max_sampson_sq) {
  const Eigen::Matrix3d e = Skew(t) * r;
  std::vector<int> inliers;
  for (size_t i = 0; i < c.x1.size(); ++i) {
    if (SampsonSquared(e, c.x1[i], c.x2[i]) > max_sampson_sq) continue;
    double d1 = 0, d2 = 0;
    if (TriangulateDepths(r, t, c.x1[i], c.x2[i], &d1, &d2) && d1 > 0 && d2 > 0)
      inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

// The best of E's four decompositions (most cheirality-consistent inliers).
PoseHypothesis DecomposeEssential(const Eigen::Matrix3d& e, const Correspondences& c,
                                  double max_sampson_sq) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(e, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU(), v = svd.matrixV();
  if (u.determinant() < 0) u = -u;
  if (v.determinant() < 0) v = -v;
  Eigen::Matrix3d w;
  w << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const Eigen::Matrix3d r1 = u * w * v.transpose(), r2 = u * w.transpose() * v.transpose();
  const Eigen::Vector3d t = u.col(2).normalized();
  PoseHypothesis best{Eigen::Matrix3d::Identity(), t, {}};
  for (const Eigen::Matrix3d& r : {r1, r2})
    for (const Eigen::Vector3d& tt : {t, Eigen::Vector3d(-t)}) {
      std::vector<int> inliers = CheiralInliers(c, r, tt, max_sampson_sq);
      if (inliers.size() > best.inliers.size()) best = {r, tt, std::move(inliers)};
    }
  return best;
}

// Sampson distance in pixels (normalised distance times the focal length) of one correspondence
// under E = [t]x R(angle_axis).
struct SampsonCost {
  SampsonCost(const Eigen::Vector3d& x1, const Eigen::Vector3d& x2, double focal)
      : x1_(x1), x2_(x2), focal_(focal) {}
  template <typename T>
  bool operator()(const T* angle_axis, const T* t, T* residual) const {
    T r[9];
    ceres::AngleAxisToRotationMatrix(angle_axis, r);  // column-major
    Eigen::Map<const Eigen::Matrix<T, 3, 3>> rm(r);
    Eigen::Matrix<T, 3, 3> tx;
    tx << T(0), -t[2], t[1], t[2], T(0), -t[0], -t[1], t[0], T(0);
    const Eigen::Matrix<T, 3, 3> e = tx * rm;
    const Eigen::Matrix<T, 3, 1> ex1 = e * x1_.cast<T>();
    const Eigen::Matrix<T, 3, 1> etx2 = e.transpose() * x2_.cast<T>();
    const T num = x2_.cast<T>().dot(ex1);
    const T den = ex1(0) * ex1(0) + ex1(1) * ex1(1) + etx2(0) * etx2(0) + etx2(1) * etx2(1);
    residual[0] = T(focal_) * num / ceres::sqrt(den + T(1e-30));
    return true;
  }
  Eigen::Vector3d x1_, x2_;
  double focal_;
};

void RefinePose(const Correspondences& c, const std::vector<int>& inliers, double focal,
                double threshold_px, PoseHypothesis* pose) {
  double angle_axis[3],
      t[3] = {pose->translation.x(), pose->translation.y(), pose->translation.z()};
  const Eigen::Matrix3d r = pose->rotation;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(r.data()), angle_axis);
  ceres::Problem problem;
  for (int i : inliers)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SampsonCost, 1, 3, 3>(
                                 new SampsonCost(c.x1[i], c.x2[i], focal)),
                             new ceres::CauchyLoss(threshold_px / 2), angle_axis, t);
  problem.SetManifold(t, new ceres::SphereManifold<3>());
  ceres::Solver::Options options;
  options.max_num_iterations = 20;
  options.linear_solver_type = ceres::DENSE_QR;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return;
  Eigen::Matrix3d refined;
  ceres::AngleAxisToRotationMatrix(angle_axis, ceres::ColumnMajorAdapter3x3(refined.data()));
  pose->rotation = refined;
  pose->translation = Eigen::Vector3d(t[0], t[1], t[2]).normalized();
}

// Five-point RANSAC (OpenCV, Nister's solver) on the normalised correspondences. COLMAP's stored
// E and F are often wrong on hand captures: the table plane dominates the matches, F is then
// degenerate, and COLMAP's E fits only part of the inliers. Returns the essential matrices found.
std::vector<Eigen::Matrix3d> FivePointEssentials(const Correspondences& c, double threshold) {
  std::vector<cv::Point2d> p1, p2;
  for (size_t i = 0; i < c.x1.size(); ++i) {
    p1.emplace_back(c.x1[i].x(), c.x1[i].y());
    p2.emplace_back(c.x2[i].x(), c.x2[i].y());
  }
  cv::Mat mask;
  const cv::Mat e = cv::findEssentialMat(p1, p2, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.9999,
                                         threshold, 2000, mask);
  std::vector<Eigen::Matrix3d> out;
  for (int k = 0; k + 3 <= e.rows; k += 3) {
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) m(r, col) = e.at<double>(k + r, col);
    out.push_back(m);
  }
  return out;
}

}  // namespace

int ViewGraph::NumValid() const {
  return static_cast<int>(
      std::count_if(pairs.begin(), pairs.end(), [](const ImagePair& p) { return p.valid; }));
}

double RotationAngleDeg(const Eigen::Matrix3d& rotation) {
  const double c = std::clamp((rotation.trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * kRadToDeg;
}

bool EstimateRelativePose(const DbTwoViewGeometry& geometry, const Camera& camera1,
                          const Camera& camera2, const std::vector<Eigen::Vector2d>& keypoints1,
                          const std::vector<Eigen::Vector2d>& keypoints2,
                          const RelativePoseOptions& options, ImagePair* pair) {
  Correspondences c;
  for (const auto& [i1, i2] : geometry.inliers) {
    if (i1 >= keypoints1.size() || i2 >= keypoints2.size()) continue;
    c.x1.push_back(NormalizedFromImage(camera1, keypoints1[i1]).homogeneous());
    c.x2.push_back(NormalizedFromImage(camera2, keypoints2[i2]).homogeneous());
    c.matches.emplace_back(i1, i2);
  }
  if (static_cast<int>(c.matches.size()) < options.min_inliers) return false;
  const double focal = 0.5 * (FocalLengthX(camera1) + FocalLengthX(camera2));
  const double max_sampson_sq = std::pow(options.max_sampson_error_px / focal, 2);

  std::vector<Eigen::Matrix3d> candidates =
      FivePointEssentials(c, options.max_sampson_error_px / focal);
  if (geometry.E.norm() > 0) candidates.push_back(geometry.E);
  if (geometry.F.norm() > 0)
    candidates.push_back(Intrinsics(camera2).transpose() * geometry.F * Intrinsics(camera1));
  PoseHypothesis best{Eigen::Matrix3d::Identity(), Eigen::Vector3d::UnitX(), {}};
  for (const Eigen::Matrix3d& e : candidates) {
    PoseHypothesis h = DecomposeEssential(e, c, max_sampson_sq);
    if (h.inliers.size() > best.inliers.size()) best = std::move(h);
  }
  if (static_cast<int>(best.inliers.size()) < options.min_inliers) return false;
  if (options.refine) {
    RefinePose(c, best.inliers, focal, options.max_sampson_error_px, &best);
    best.inliers = CheiralInliers(c, best.rotation, best.translation, max_sampson_sq);
    if (static_cast<int>(best.inliers.size()) < options.min_inliers) return false;
  }
  pair->image_id1 = geometry.image_id1;
  pair->image_id2 = geometry.image_id2;
  pair->rotation = best.rotation;
  pair->direction = best.translation;
  pair->inliers.clear();
  for (int i : best.inliers) pair->inliers.push_back(c.matches[i]);
  pair->valid = true;
  return true;
}

ViewGraph BuildViewGraph(const MatchDatabase& db, const RelativePoseOptions& options, int threads) {
  std::vector<ImagePair> pairs(db.pairs.size());
  std::vector<char> ok(db.pairs.size(), 0);
  const auto estimate = [&](int i) {
    const DbTwoViewGeometry& g = db.pairs[i];
    const DbImage& image1 = db.images.at(g.image_id1);
    const DbImage& image2 = db.images.at(g.image_id2);
    ok[i] =
        EstimateRelativePose(g, db.cameras.at(image1.camera_id), db.cameras.at(image2.camera_id),
                             image1.keypoints, image2.keypoints, options, &pairs[i]);
  };
  if (threads == 1) {
    for (int i = 0; i < static_cast<int>(pairs.size()); ++i) estimate(i);
  } else {
    ParallelFor(0, static_cast<int>(pairs.size()), estimate);
  }
  ViewGraph graph;
  for (size_t i = 0; i < pairs.size(); ++i)
    if (ok[i]) graph.pairs.push_back(std::move(pairs[i]));
  return graph;
}

int FilterByTriangleLoops(ViewGraph* graph, double max_loop_error_deg) {
  // Adjacency of valid edges: for image a, neighbour b -> edge index.
  std::map<uint32_t, std::map<uint32_t, int>> adjacent;
  for (int e = 0; e < static_cast<int>(graph->pairs.size()); ++e) {
    const ImagePair& p = graph->pairs[e];
    if (!p.valid) continue;
    adjacent[p.image_id1][p.image_id2] = e;
    adjacent[p.image_id2][p.image_id1] = e;
  }
  // Rotation cam_b_from_cam_a along an edge, in either direction.
  const auto relative = [&](uint32_t a, uint32_t b) -> Eigen::Matrix3d {
    const ImagePair& p = graph->pairs[adjacent.at(a).at(b)];
    return p.image_id1 == a ? p.rotation : p.rotation.transpose();
  };
  std::vector<int> triangles(graph->pairs.size(), 0), consistent(graph->pairs.size(), 0);
  for (const auto& [a, neighbours] : adjacent)
    for (const auto& [b, eab] : neighbours) {
      if (b <= a) continue;
      for (const auto& [c, ebc] : adjacent.at(b)) {
        if (c <= b || !adjacent.at(a).count(c)) continue;
        const int eac = adjacent.at(a).at(c);
        const Eigen::Matrix3d loop = relative(c, a) * relative(b, c) * relative(a, b);
        const bool good = RotationAngleDeg(loop) <= max_loop_error_deg;
        for (int e : {eab, ebc, eac}) {
          ++triangles[e];
          consistent[e] += good;
        }
      }
    }
  int removed = 0;
  for (size_t e = 0; e < graph->pairs.size(); ++e)
    if (graph->pairs[e].valid && triangles[e] > 0 && consistent[e] == 0) {
      graph->pairs[e].valid = false;
      ++removed;
    }
  return removed;
}

int FilterByGlobalRotations(ViewGraph* graph, const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                            double max_error_deg) {
  int removed = 0;
  for (ImagePair& p : graph->pairs) {
    if (!p.valid) continue;
    const auto r1 = rotations.find(p.image_id1), r2 = rotations.find(p.image_id2);
    const bool bad = r1 == rotations.end() || r2 == rotations.end() ||
                     RotationAngleDeg(p.rotation.transpose() * r2->second *
                                      r1->second.transpose()) > max_error_deg;
    if (bad) {
      p.valid = false;
      ++removed;
    }
  }
  return removed;
}

std::vector<uint32_t> KeepLargestComponent(ViewGraph* graph) {
  std::map<uint32_t, uint32_t> parent;
  const std::function<uint32_t(uint32_t)> find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const ImagePair& p : graph->pairs) {
    if (!p.valid) continue;
    for (uint32_t id : {p.image_id1, p.image_id2})
      if (!parent.count(id)) parent[id] = id;
    parent[find(p.image_id1)] = find(p.image_id2);
  }
  std::map<uint32_t, std::vector<uint32_t>> components;
  for (const auto& [id, unused] : parent) components[find(id)].push_back(id);
  std::vector<uint32_t> largest;
  for (auto& [root, members] : components)
    if (members.size() > largest.size()) largest = members;
  const std::set<uint32_t> keep(largest.begin(), largest.end());
  for (ImagePair& p : graph->pairs)
    if (p.valid && !keep.count(p.image_id1)) p.valid = false;
  return largest;
}

}  // namespace handrig
