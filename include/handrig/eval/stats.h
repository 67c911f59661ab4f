#pragma once
// Summary statistics of error samples (distances, angles); units are those of the samples.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace handrig {

struct ErrorStats {
  size_t count = 0;
  double mean = 0, median = 0, p95 = 0, max = 0;  // all 0 when count == 0
};

// Percentiles interpolate linearly between order statistics. HR_CHECKs that no value is NaN.
ErrorStats ComputeErrorStats(std::vector<double> values);

// The `fraction` (0..1) percentile, interpolated as above; 0 for no values.
double Percentile(std::vector<double> values, double fraction);

// Fraction of values <= threshold; 0 for no values.
double FractionWithin(const std::vector<double>& values, double threshold);

// {"mean<suffix>": mean * factor, "median<suffix>": ..., "p95<suffix>": ..., "max<suffix>": ...},
// e.g. factor 1000 and suffix "_mm" for errors in metres reported in millimetres.
nlohmann::json StatsToJson(const ErrorStats& stats, double factor, const std::string& suffix);

}  // namespace handrig
