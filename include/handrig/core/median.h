#pragma once
// The median of a sample by a partial sort: the element at index size / 2 of the sorted values
// (the upper of the two middle ones for an even count, never their average), so the result is
// always one of the values. `if_empty` for no values.
#include <algorithm>
#include <vector>

namespace handrig {

template <typename T>
T UpperMedian(std::vector<T> values, T if_empty) {
  if (values.empty()) return if_empty;
  const auto middle = values.begin() + values.size() / 2;
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace handrig
