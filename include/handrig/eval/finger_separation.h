#pragma once
// Are the fingers apart where the GT fingers are apart? (The mesh acceptance: each finger separate
// along >= 90 % of its length where the GT fingers are separate.)
//
// For each pair of neighbouring digits (thumb-index, index-middle, middle-ring, ring-pinky) and
// num_samples fractions t in (0, 1] along both digits' GT bone chains (thumb from its MCP, fingers
// from their MCP, to the TIP, by arc length), the midpoint of the two axis points at t is a gap
// sample where it lies outside the GT hand; the reconstruction separates the pair there when the
// midpoint lies outside its mesh too. A webbing that does not reach the midpoint's height is not
// seen. Inside: the first hit of at least 4 of 6 rays (about the axis directions) is a back face,
// so a mesh with small holes still gives an answer.
//
// Also reported, beside that criterion: the same fraction over the wide gaps only, where the GT
// gap is at least min_gap_width across (the two GT surfaces along the line between the axis
// points). Fingers lying side by side leave gaps of 0.3-1.4 mm half-width (flat25L), narrower than
// the mesher's sample spacing (1 mm) and grid (0.7 mm): separation there tells the photos' limit,
// the wide gaps tell whether the mesher bridges what the cameras could resolve.
//
// Frames and units: meshes and joints in the same frame (the GT's, metres).
#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>

#include "handrig/core/hand_joints.h"
#include "handrig/io/ply.h"

namespace handrig {

inline constexpr int kNumDigitPairs = 4;  // (thumb, index), (index, middle), ...

struct FingerSeparation {
  std::array<int, kNumDigitPairs> gap_samples{};  // samples outside the GT hand
  // Per pair: of the gap samples, the fraction outside the reconstruction (NaN without gaps).
  std::array<double, kNumDigitPairs> separated{};
  std::array<double, kNumDigits> finger_separated{};  // per digit: the least of its pairs
  double min_separated = 0;                           // over the pairs with gap samples
  // The same over the gap samples where the GT gap is at least min_gap_width wide.
  std::array<int, kNumDigitPairs> wide_gap_samples{};
  std::array<double, kNumDigitPairs> separated_wide{};
  double min_separated_wide = 0;
  double min_gap_width = 0;
};

// min_gap_width in the meshes' unit (2 mm for metres).
FingerSeparation CompareFingerSeparation(const TriangleMesh& rec, const TriangleMesh& gt,
                                         const std::array<Eigen::Vector3d, kNumHandJoints>& joints,
                                         int num_samples = 50, double min_gap_width = 0.002);

// Keys: pairs [{digits: [a, b], gap_samples, separated, wide_gap_samples, separated_wide}],
// finger_separated (5 numbers, thumb first; null where unknown), min_separated,
// min_separated_wide, min_gap_width.
nlohmann::json ToJson(const FingerSeparation& separation);

}  // namespace handrig
