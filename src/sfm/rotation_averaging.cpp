// Spanning-tree initialisation and IRLS refinement of global rotations.
#include "handrig/sfm/rotation_averaging.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>

#include "handrig/core/log.h"

namespace handrig {

namespace {

constexpr double kDegToRad = M_PI / 180.0;

Eigen::Vector3d LogRotation(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d ExpRotation(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// Rotations of the tree (Kruskal on descending weight, then breadth-first propagation from the
// smallest image id of the component of the heaviest edge).
std::map<uint32_t, Eigen::Matrix3d> SpanningTreeRotations(
    const std::vector<RelativeRotation>& edges) {
  std::vector<int> order(edges.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return edges[a].weight > edges[b].weight; });
  std::map<uint32_t, uint32_t> parent;
  const auto find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const RelativeRotation& e : edges)
    parent[e.image_id1] = e.image_id1, parent[e.image_id2] = e.image_id2;
  std::map<uint32_t, std::vector<int>> tree;  // image -> tree edges
  for (int i : order) {
    const uint32_t a = find(edges[i].image_id1), b = find(edges[i].image_id2);
    if (a == b) continue;
    parent[a] = b;
    tree[edges[i].image_id1].push_back(i);
    tree[edges[i].image_id2].push_back(i);
  }
  const uint32_t heaviest_root = find(edges[order[0]].image_id1);
  uint32_t root = edges[order[0]].image_id1;
  for (const auto& [id, unused] : parent)
    if (find(id) == heaviest_root) {
      root = id;
      break;
    }
  std::map<uint32_t, Eigen::Matrix3d> rotations{{root, Eigen::Matrix3d::Identity()}};
  std::queue<uint32_t> queue;
  queue.push(root);
  while (!queue.empty()) {
    const uint32_t a = queue.front();
    queue.pop();
    for (int i : tree[a]) {
      const RelativeRotation& e = edges[i];
      const bool forward = e.image_id1 == a;
      const uint32_t b = forward ? e.image_id2 : e.image_id1;
      if (rotations.count(b)) continue;
      // R_2 = R_12 R_1, R_1 = R_12^T R_2.
      rotations[b] = forward ? Eigen::Matrix3d(e.rotation * rotations[a])
                             : Eigen::Matrix3d(e.rotation.transpose() * rotations[a]);
      queue.push(b);
    }
  }
  return rotations;
}

enum class Weighting { kL1, kGemanMcClure };

// One IRLS phase. Returns the number of iterations run.
int RefineRotations(const std::vector<RelativeRotation>& edges, Weighting weighting, int iterations,
                    const RotationAveragingOptions& options, uint32_t gauge,
                    std::map<uint32_t, Eigen::Matrix3d>* rotations) {
  std::map<uint32_t, int> index;  // image -> block index of its update (gauge excluded)
  for (const auto& [id, unused] : *rotations)
    if (id != gauge) index.emplace(id, static_cast<int>(index.size()));
  const int n = static_cast<int>(index.size());
  if (n == 0) return 0;
  std::vector<int> used;
  for (int i = 0; i < static_cast<int>(edges.size()); ++i)
    if (rotations->count(edges[i].image_id1) && rotations->count(edges[i].image_id2))
      used.push_back(i);
  const double sigma = options.geman_mcclure_sigma_deg * kDegToRad;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  int iteration = 0;
  for (; iteration < iterations; ++iteration) {
    std::vector<Eigen::Triplet<double>> triplets;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * n);
    for (int i : used) {
      const RelativeRotation& e = edges[i];
      const Eigen::Matrix3d& r1 = rotations->at(e.image_id1);
      const Eigen::Matrix3d& r2 = rotations->at(e.image_id2);
      const Eigen::Vector3d res = LogRotation(r2.transpose() * e.rotation * r1);
      const double norm = res.norm();
      const double w = weighting == Weighting::kL1
                           ? 1.0 / std::max(norm, 1e-4 * kDegToRad)
                           : std::pow(sigma * sigma / (norm * norm + sigma * sigma), 2);
      // Residual after the update: res + w1 - w2. Normal equations of sum w |res + w1 - w2|^2.
      const auto add = [&](uint32_t a, uint32_t b, double sign_ab) {
        const auto ia = index.find(a), ib = index.find(b);
        if (ia == index.end()) return;
        for (int k = 0; k < 3; ++k) {
          triplets.emplace_back(3 * ia->second + k, 3 * ia->second + k, w);
          if (ib != index.end()) triplets.emplace_back(3 * ia->second + k, 3 * ib->second + k, -w);
        }
        rhs.segment<3>(3 * ia->second) -= sign_ab * w * res;
      };
      add(e.image_id1, e.image_id2, 1.0);
      add(e.image_id2, e.image_id1, -1.0);
    }
    // A tiny diagonal keeps an image whose edges all got zero weight solvable.
    for (int k = 0; k < 3 * n; ++k) triplets.emplace_back(k, k, 1e-9);
    Eigen::SparseMatrix<double> a(3 * n, 3 * n);
    a.setFromTriplets(triplets.begin(), triplets.end());
    if (iteration == 0) solver.analyzePattern(a);
    solver.factorize(a);
    if (solver.info() != Eigen::Success) break;
    const Eigen::VectorXd step = solver.solve(rhs);
    double largest = 0;
    for (auto& [id, r] : *rotations) {
      const auto it = index.find(id);
      if (it == index.end()) continue;
      const Eigen::Vector3d w = step.segment<3>(3 * it->second);
      largest = std::max(largest, w.norm());
      r = r * ExpRotation(w);
    }
    if (largest < options.convergence_deg * kDegToRad) break;
  }
  return iteration;
}

}  // namespace

std::map<uint32_t, Eigen::Matrix3d> AverageRotations(const std::vector<RelativeRotation>& edges,
                                                     const RotationAveragingOptions& options) {
  if (edges.empty()) return {};
  std::map<uint32_t, Eigen::Matrix3d> rotations = SpanningTreeRotations(edges);
  const uint32_t gauge = [&] {
    for (const auto& [id, r] : rotations)
      if (r.isIdentity(0)) return id;
    return rotations.begin()->first;
  }();
  const int l1 =
      RefineRotations(edges, Weighting::kL1, options.l1_iterations, options, gauge, &rotations);
  const int gm = RefineRotations(edges, Weighting::kGemanMcClure, options.robust_iterations,
                                 options, gauge, &rotations);
  spdlog::debug("rotation averaging: {} images, {} edges, {} L1 and {} Geman-McClure iterations",
                rotations.size(), edges.size(), l1, gm);
  return rotations;
}

}  // namespace handrig
