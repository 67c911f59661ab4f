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

namespace {

// The (up to four) poses of a homography between normalised coordinates (OpenCV's decomposition,
// Malis & Vargas), each with its cheirality-consistent Sampson inliers.
std::vector<PoseHypothesis> PosesFromHomography(const Eigen::Matrix3d& h, const Correspondences& c,
                                                double max_sampson_sq) {
  cv::Mat hm(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) hm.at<double>(r, col) = h(r, col);
  std::vector<cv::Mat> rotations, translations, normals;
  cv::decomposeHomographyMat(hm, cv::Mat::eye(3, 3, CV_64F), rotations, translations, normals);
  std::vector<PoseHypothesis> poses;
  for (size_t k = 0; k < rotations.size(); ++k) {
    Eigen::Matrix3d r;
    Eigen::Vector3d t;
    for (int i = 0; i < 3; ++i) {
      t(i) = translations[k].at<double>(i);
      for (int j = 0; j < 3; ++j) r(i, j) = rotations[k].at<double>(i, j);
    }
    if (t.norm() < 1e-9) continue;  // a pure rotation: no epipolar geometry to score
    t.normalize();
    poses.push_back({r, t, CheiralInliers(c, r, t, max_sampson_sq)});
  }
  return poses;
}

// Homographies (normalised coordinates) of the dominant planes: RANSAC, then RANSAC again on the
// matches the planes found so far leave out (table, backdrop, a shifted copy of a texture). On
// hand24 COLMAP's stored H brings most of the gain; our two planes cover the pairs whose stored H
// is the copy's (the repeated-texture test).
std::vector<Eigen::Matrix3d> DominantHomographies(const Correspondences& c, double threshold,
                                                  int max_planes) {
  constexpr int kMinPlaneMatches = 15;
  std::vector<int> rest(c.x1.size());
  std::iota(rest.begin(), rest.end(), 0);
  std::vector<Eigen::Matrix3d> out;
  while (static_cast<int>(out.size()) < max_planes &&
         static_cast<int>(rest.size()) >= kMinPlaneMatches) {
    std::vector<cv::Point2d> p1, p2;
    for (int i : rest) {
      p1.emplace_back(c.x1[i].x(), c.x1[i].y());
      p2.emplace_back(c.x2[i].x(), c.x2[i].y());
    }
    cv::Mat mask;
    const cv::Mat h = cv::findHomography(p1, p2, cv::RANSAC, threshold, mask, 2000, 0.999);
    if (h.empty() || cv::countNonZero(mask) < kMinPlaneMatches) break;
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) m(r, col) = h.at<double>(r, col);
    out.push_back(m);
    std::vector<int> left;
    for (size_t k = 0; k < rest.size(); ++k)
      if (!mask.at<uchar>(static_cast<int>(k))) left.push_back(rest[k]);
    rest = std::move(left);
  }
  return out;
}

// Every pose hypothesis of a pair: the decompositions of the five-point RANSAC's essential
// matrices, of COLMAP's E and F (with the focal priors), and of the homographies of the dominant
// planes (COLMAP's H and our own; a plane's homography has the true pose among its
// decompositions, while a near-planar scene's E is ill-conditioned).
std::vector<PoseHypothesis> PoseHypotheses(const DbTwoViewGeometry& geometry, const Camera& camera1,
                                           const Camera& camera2, const Correspondences& c,
                                           double focal, const RelativePoseOptions& options) {
  const double threshold = options.max_sampson_error_px / focal;
  const double max_sampson_sq = threshold * threshold;
  std::vector<Eigen::Matrix3d> essentials = FivePointEssentials(c, threshold);
  if (geometry.E.norm() > 0) essentials.push_back(geometry.E);
  if (geometry.F.norm() > 0)
    essentials.push_back(Intrinsics(camera2).transpose() * geometry.F * Intrinsics(camera1));
  std::vector<PoseHypothesis> hypotheses;
  for (const Eigen::Matrix3d& e : essentials)
    hypotheses.push_back(DecomposeEssential(e, c, max_sampson_sq));
  std::vector<Eigen::Matrix3d> homographies = DominantHomographies(c, 2 * threshold, 2);
  if (geometry.H.norm() > 0)
    homographies.push_back(Intrinsics(camera2).inverse() * geometry.H * Intrinsics(camera1));
  for (const Eigen::Matrix3d& h : homographies)
    for (PoseHypothesis& p : PosesFromHomography(h, c, max_sampson_sq))
      hypotheses.push_back(std::move(p));
  return hypotheses;
}

// Refines a hypothesis on its inliers' Sampson error and recounts its inliers.
void Refine(const Correspondences& c, double focal, const RelativePoseOptions& options,
            PoseHypothesis* h) {
  if (!options.refine) return;
  RefinePose(c, h->inliers, focal, options.max_sampson_error_px, h);
  h->inliers = CheiralInliers(c, h->rotation, h->translation,
                              std::pow(options.max_sampson_error_px / focal, 2));
}

bool SameRotation(const PoseHypothesis& a, const PoseHypothesis& b, double tolerance_deg) {
  return RotationAngleDeg(a.rotation.transpose() * b.rotation) < tolerance_deg;
}

// The refined poses of a pair, most inliers first, with pairwise different rotations: the best one
// and up to max_alternatives others with enough support. Among the hypotheses, most inliers first,
// each one not near a pose already kept is refined and kept. (A five-point RANSAC on the matches
// that no kept pose explains found no further true pose on hand24 and cost 40 % of the view
// graph's time: left out.)
std::vector<PoseHypothesis> DistinctPoses(std::vector<PoseHypothesis> hypotheses,
                                          const Correspondences& c, double focal,
                                          const RelativePoseOptions& options) {
  std::stable_sort(hypotheses.begin(), hypotheses.end(),
                   [](auto& a, auto& b) { return a.inliers.size() > b.inliers.size(); });
  const size_t wanted = 1 + options.max_alternatives;
  std::vector<PoseHypothesis> kept;
  const auto keep = [&](PoseHypothesis h) {
    if (static_cast<int>(h.inliers.size()) < options.min_inliers) return;
    for (const PoseHypothesis& k : kept)
      if (SameRotation(k, h, options.min_alternative_deg)) return;
    Refine(c, focal, options, &h);
    if (static_cast<int>(h.inliers.size()) < options.min_inliers) return;
    for (const PoseHypothesis& k : kept)
      if (SameRotation(k, h, options.min_alternative_deg)) return;
    kept.push_back(std::move(h));
  };
  for (PoseHypothesis& h : hypotheses) {
    if (kept.size() >= wanted) break;
    keep(std::move(h));
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [](auto& a, auto& b) { return a.inliers.size() > b.inliers.size(); });
  if (!kept.empty()) {
    const double min_support = options.min_alternative_support * kept.front().inliers.size();
    kept.erase(std::remove_if(kept.begin() + 1, kept.end(),
                              [&](auto& h) { return h.inliers.size() < min_support; }),
               kept.end());
    if (kept.size() > wanted) kept.resize(wanted);
  }
  return kept;
}

RelativePose ToRelativePose(const PoseHypothesis& h, const Correspondences& c) {
  RelativePose pose{h.rotation, h.translation, {}};
  for (int i : h.inliers) pose.inliers.push_back(c.matches[i]);
  return pose;
}

}  // namespace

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
  const std::vector<PoseHypothesis> poses = DistinctPoses(
      PoseHypotheses(geometry, camera1, camera2, c, focal, options), c, focal, options);
  if (poses.empty()) return false;
  pair->image_id1 = geometry.image_id1;
  pair->image_id2 = geometry.image_id2;
  const RelativePose best = ToRelativePose(poses.front(), c);
  pair->rotation = best.rotation;
  pair->direction = best.direction;
  pair->inliers = best.inliers;
  pair->alternatives.clear();
  for (size_t k = 1; k < poses.size(); ++k)
    pair->alternatives.push_back(ToRelativePose(poses[k], c));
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

int ChooseAlternativesByLoops(ViewGraph* graph, double max_loop_error_deg, int passes) {
  std::map<uint32_t, std::map<uint32_t, int>> adjacent;  // image -> neighbour -> edge
  for (int e = 0; e < static_cast<int>(graph->pairs.size()); ++e) {
    const ImagePair& p = graph->pairs[e];
    if (!p.valid) continue;
    adjacent[p.image_id1][p.image_id2] = e;
    adjacent[p.image_id2][p.image_id1] = e;
  }
  std::vector<int> choice(graph->pairs.size(), 0);  // 0: the best pose, k: alternative k - 1
  const auto rotation_of = [&](int e, int k) -> const Eigen::Matrix3d& {
    const ImagePair& p = graph->pairs[e];
    return k == 0 ? p.rotation : p.alternatives[k - 1].rotation;
  };
  // cam_b_from_cam_a along the edge between a and b, with the edge's current choice.
  const auto relative = [&](uint32_t a, uint32_t b) -> Eigen::Matrix3d {
    const int e = adjacent.at(a).at(b);
    const Eigen::Matrix3d& r = rotation_of(e, choice[e]);
    return graph->pairs[e].image_id1 == a ? r : r.transpose();
  };
  // Triangles through edge e (pose k, a -> b) that close, with the other edges' current choices.
  const auto closed_triangles = [&](int e, int k) {
    const ImagePair& p = graph->pairs[e];
    const uint32_t a = p.image_id1, b = p.image_id2;
    const Eigen::Matrix3d& ab = rotation_of(e, k);
    int closed = 0;
    for (const auto& [c, unused] : adjacent.at(b)) {
      if (c == a || !adjacent.at(a).count(c)) continue;
      closed += RotationAngleDeg(relative(c, a) * relative(b, c) * ab) <= max_loop_error_deg;
    }
    return closed;
  };
  for (int pass = 0; pass < passes; ++pass) {
    bool changed = false;
    for (int e = 0; e < static_cast<int>(graph->pairs.size()); ++e) {
      const ImagePair& p = graph->pairs[e];
      if (!p.valid || p.alternatives.empty()) continue;
      int best = choice[e], best_closed = closed_triangles(e, choice[e]);
      for (int k = 0; k <= static_cast<int>(p.alternatives.size()); ++k) {
        if (k == choice[e]) continue;
        const int closed = closed_triangles(e, k);
        if (closed > best_closed) best = k, best_closed = closed;
      }
      if (best != choice[e]) choice[e] = best, changed = true;
    }
    if (!changed) break;
  }
  int switched = 0;
  for (size_t e = 0; e < graph->pairs.size(); ++e) {
    if (choice[e] == 0) continue;
    ImagePair& p = graph->pairs[e];
    RelativePose& alternative = p.alternatives[choice[e] - 1];
    std::swap(p.rotation, alternative.rotation);
    std::swap(p.direction, alternative.direction);
    std::swap(p.inliers, alternative.inliers);
    ++switched;
  }
  return switched;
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
