// GLOMAP-style global positioning with Ceres.
#include "handrig/sfm/positioning.h"

#include <ceres/ceres.h>

#include <random>

#include "handrig/core/log.h"

namespace handrig {

namespace {

// v - s * (point - centre)
struct RayCost {
  explicit RayCost(const Eigen::Vector3d& ray) : ray_(ray) {}
  template <typename T>
  bool operator()(const T* centre, const T* point, const T* scale, T* residual) const {
    for (int k = 0; k < 3; ++k) residual[k] = T(ray_[k]) - scale[0] * (point[k] - centre[k]);
    return true;
  }
  Eigen::Vector3d ray_;
};

}  // namespace

GlobalPositioningResult SolveGlobalPositions(const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                                             const std::vector<BearingTrack>& tracks,
                                             const GlobalPositioningOptions& options) {
  GlobalPositioningResult result;
  std::mt19937 random(options.seed);
  std::uniform_real_distribution<double> uniform(-options.init_extent, options.init_extent);
  const auto random_vector = [&] {
    return Eigen::Vector3d(uniform(random), uniform(random), uniform(random));
  };

  // Centres, points and scales each in one array: Ceres orders the blocks of a group by their
  // addresses, and separate heap nodes would give an order that changes from run to run.
  std::vector<Eigen::Vector3d> centres;
  std::map<uint32_t, size_t> centre_of;  // image id -> index in centres
  for (const auto& [id, r] : rotations) {
    centre_of[id] = centres.size();
    centres.push_back(random_vector());
  }
  std::vector<Eigen::Vector3d> points(tracks.size());
  size_t num_observations = 0;
  for (const BearingTrack& t : tracks) num_observations += t.views.size();
  std::vector<double> scales;
  scales.reserve(num_observations);  // no reallocation: Ceres keeps pointers into it

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(options.huber_threshold);
  auto* ordering = new ceres::ParameterBlockOrdering;
  std::map<uint32_t, bool> constrained;
  for (size_t t = 0; t < tracks.size(); ++t) {
    points[t] = random_vector();
    for (const auto& [image_id, ray] : tracks[t].views) {
      const auto r = rotations.find(image_id);
      if (r == rotations.end()) continue;
      scales.push_back(1.0);
      double* scale = &scales.back();
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RayCost, 3, 3, 3, 1>(
                                   new RayCost(r->second.transpose() * ray.normalized())),
                               &loss, centres[centre_of.at(image_id)].data(), points[t].data(),
                               scale);
      problem.SetParameterLowerBound(scale, 0, 1e-5);
      ordering->AddElementToGroup(scale, 0);
      ordering->AddElementToGroup(points[t].data(), 1);
      constrained[image_id] = true;
    }
  }
  for (const auto& [id, k] : centre_of)
    if (constrained.count(id)) ordering->AddElementToGroup(centres[k].data(), 2);
  if (problem.NumResidualBlocks() == 0) {
    delete ordering;
    return result;
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_SCHUR;
  solver.linear_solver_ordering.reset(ordering);
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = 1;  // reproducible: see BundleAdjust (reconstruction.cpp)
  solver.function_tolerance = 1e-8;
  solver.parameter_tolerance = 1e-10;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  spdlog::debug("global positioning: {}", summary.BriefReport());
  result.usable = summary.IsSolutionUsable();
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.iterations = static_cast<int>(summary.iterations.size());
  for (const auto& [id, k] : centre_of)
    if (constrained.count(id)) result.centres[id] = centres[k];
  result.points = std::move(points);
  return result;
}

}  // namespace handrig
