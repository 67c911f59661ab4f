#include "handrig/sfm/rotation_averaging.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "handrig/sfm/view_graph.h"

namespace handrig {
namespace {

Eigen::Matrix3d RandomRotation(std::mt19937& rng, double max_angle_rad) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0, max_angle_rad);
  const Eigen::Vector3d axis = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
  return Eigen::AngleAxisd(uniform(rng), axis).toRotationMatrix();
}

// Cameras on a ring looking inwards, each matched with its 8 nearest neighbours on each side.
struct SyntheticGraph {
  std::map<uint32_t, Eigen::Matrix3d> truth;
  std::vector<RelativeRotation> edges;
  int outliers = 0;
};

SyntheticGraph MakeGraph(int num_images, double outlier_fraction, double noise_deg, unsigned seed) {
  std::mt19937 rng(seed);
  SyntheticGraph g;
  for (int i = 0; i < num_images; ++i) g.truth[i + 1] = RandomRotation(rng, M_PI);
  std::uniform_real_distribution<double> uniform(0, 1);
  for (int i = 0; i < num_images; ++i)
    for (int d = 1; d <= 8; ++d) {
      const uint32_t a = i + 1, b = (i + d) % num_images + 1;
      Eigen::Matrix3d r = g.truth[b] * g.truth[a].transpose();
      if (uniform(rng) < outlier_fraction) {
        r = RandomRotation(rng, M_PI) * r;  // a wrong relative rotation, anywhere
        ++g.outliers;
      } else {
        r = RandomRotation(rng, noise_deg * M_PI / 180) * r;
      }
      g.edges.push_back({a, b, r, 100 + 100 * uniform(rng)});
    }
  return g;
}

// Largest rotation error after the best global alignment (gauge): R_est_i ~ R_true_i * G.
std::vector<double> ErrorsDeg(const SyntheticGraph& g,
                              const std::map<uint32_t, Eigen::Matrix3d>& est) {
  // Align on the first image (any image works up to the errors themselves); then take the mean
  // alignment by chordal averaging of all per-image alignments.
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& [id, r] : est) sum += g.truth.at(id).transpose() * r;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d align = svd.matrixU() * svd.matrixV().transpose();
  if (align.determinant() < 0) align = -align;
  std::vector<double> errors;
  for (const auto& [id, r] : est)
    errors.push_back(RotationAngleDeg((g.truth.at(id) * align).transpose() * r));
  return errors;
}

TEST(RotationAveraging, RecoversRotationsWith20PercentOutlierEdges) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const SyntheticGraph g = MakeGraph(60, 0.2, 0.05, seed);
    ASSERT_GT(g.outliers, 60);
    const auto est = AverageRotations(g.edges, RotationAveragingOptions{});
    ASSERT_EQ(est.size(), g.truth.size());
    const std::vector<double> errors = ErrorsDeg(g, est);
    const double worst = *std::max_element(errors.begin(), errors.end());
    EXPECT_LT(worst, 0.1) << "seed " << seed;
  }
}

TEST(RotationAveraging, ExactOnNoiseFreeInliers) {
  const SyntheticGraph g = MakeGraph(20, 0.0, 0.0, 7);
  const auto est = AverageRotations(g.edges, RotationAveragingOptions{});
  for (double e : ErrorsDeg(g, est)) EXPECT_LT(e, 1e-6);
}

TEST(RotationAveraging, ResultFilterFlagsTheOutlierEdges) {
  const SyntheticGraph g = MakeGraph(40, 0.2, 0.05, 11);
  const auto est = AverageRotations(g.edges, RotationAveragingOptions{});
  ViewGraph graph;
  int far_outliers = 0;  // a random "outlier" can land within 5 degrees of the truth
  for (const RelativeRotation& e : g.edges) {
    graph.pairs.push_back(
        {e.image_id1, e.image_id2, e.rotation, Eigen::Vector3d::UnitX(), {}, true, {}});
    far_outliers += RotationAngleDeg(e.rotation.transpose() * g.truth.at(e.image_id2) *
                                     g.truth.at(e.image_id1).transpose()) > 5.1;
  }
  EXPECT_GT(far_outliers, 50);
  const int removed = FilterByGlobalRotations(&graph, est, 5);
  EXPECT_EQ(removed, far_outliers);
}

TEST(RotationAveraging, TriangleLoopsRejectOutliersOnly) {
  const SyntheticGraph g = MakeGraph(40, 0.1, 0.05, 5);
  ViewGraph graph;
  std::vector<bool> is_outlier;
  for (const RelativeRotation& e : g.edges) {
    graph.pairs.push_back(
        {e.image_id1, e.image_id2, e.rotation, Eigen::Vector3d::UnitX(), {}, true, {}});
    is_outlier.push_back(RotationAngleDeg(e.rotation.transpose() * g.truth.at(e.image_id2) *
                                          g.truth.at(e.image_id1).transpose()) > 1);
  }
  FilterByTriangleLoops(&graph, 5);
  int kept_outliers = 0, dropped_inliers = 0;
  for (size_t i = 0; i < graph.pairs.size(); ++i) {
    kept_outliers += graph.pairs[i].valid && is_outlier[i];
    dropped_inliers += !graph.pairs[i].valid && !is_outlier[i];
  }
  EXPECT_EQ(dropped_inliers, 0);
  EXPECT_LE(kept_outliers, g.outliers / 4);
}

}  // namespace
}  // namespace handrig
