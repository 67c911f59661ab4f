#include "handrig/eval/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "handrig/core/error.h"

namespace handrig {

namespace {

// Linear interpolation between the order statistics of sorted values.
double SortedPercentile(const std::vector<double>& sorted, double fraction) {
  const double at = fraction * static_cast<double>(sorted.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(at));
  const size_t above = std::min(below + 1, sorted.size() - 1);
  return sorted[below] + (at - static_cast<double>(below)) * (sorted[above] - sorted[below]);
}

}  // namespace

ErrorStats ComputeErrorStats(std::vector<double> values) {
  ErrorStats stats;
  if (values.empty()) return stats;
  for (double v : values) HR_CHECK(!std::isnan(v), "ComputeErrorStats: NaN value");
  std::sort(values.begin(), values.end());
  stats.count = values.size();
  stats.mean =
      std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
  stats.median = SortedPercentile(values, 0.5);
  stats.p95 = SortedPercentile(values, 0.95);
  stats.max = values.back();
  return stats;
}

double Percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  return SortedPercentile(values, fraction);
}

double FractionWithin(const std::vector<double>& values, double threshold) {
  if (values.empty()) return 0;
  const auto n =
      std::count_if(values.begin(), values.end(), [&](double v) { return v <= threshold; });
  return static_cast<double>(n) / static_cast<double>(values.size());
}

nlohmann::json StatsToJson(const ErrorStats& stats, double factor, const std::string& suffix) {
  return {{"mean" + suffix, stats.mean * factor},
          {"median" + suffix, stats.median * factor},
          {"p95" + suffix, stats.p95 * factor},
          {"max" + suffix, stats.max * factor}};
}

}  // namespace handrig
