// Bone-heat skin weights (Baran & Popovic 2007).
#include "handrig/rig/skin.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cstring>
#include <numeric>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"
#include "handrig/geometry/hand_proportions.h"
#include "handrig/geometry/raycast.h"
#include "handrig/geometry/segment_distance.h"

namespace handrig {

namespace {

using Clock = std::chrono::steady_clock;
double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Segment {
  Eigen::Vector3d a, b;
};

struct Bone {
  int joint = 0;
  std::vector<Segment> segments;
};

std::vector<Bone> DeformingBones(const Skeleton& s) {
  std::vector<Bone> bones;
  for (int j = 0; j < kNumRigJoints; ++j) {
    if (RigJointIsTip(j)) continue;
    Bone bone{j, {}};
    for (int c = 1; c < kNumRigJoints; ++c)
      if (RigJointParent(c) == j) bone.segments.push_back({s.position[j], s.position[c]});
    bones.push_back(std::move(bone));
  }
  return bones;
}

bool IsMetacarpal(int joint) {
  const int digit = RigJointDigit(joint);
  return digit >= 0 && joint == RigDigitJoint(digit, 0);
}

// May bone `joint` weigh a vertex whose nearest visible bone is `nearest`? (See skin.h.)
bool Allowed(int nearest, int joint) {
  if (joint == kRigWrist) return true;
  const bool same_digit = RigJointDigit(joint) == RigJointDigit(nearest);
  if (IsMetacarpal(joint)) return nearest == kRigWrist || IsMetacarpal(nearest) || same_digit;
  return same_digit && nearest != kRigWrist;
}

bool IsProximalPhalanx(int joint) {
  const int digit = RigJointDigit(joint);
  return digit >= 1 && joint == RigDigitJoint(digit, 1);
}

// A vertex dominated by a bone of digit d takes no weight from another digit's phalanges (the
// web between thumb and index is nearest the index metacarpal, but the thumb dominates it); after
// smoothing (`web`), a wrist-dominated vertex none from any phalanx. With `web`, a vertex dominated
// by a finger's proximal phalanx or metacarpal keeps the weight of the neighbouring finger's
// proximal phalanx: the skin of the web between two fingers follows both.
void ConfineToDominantDigit(const std::vector<Bone>& bones, bool web,
                            Eigen::Ref<Eigen::RowVectorXd, 0, Eigen::InnerStride<>> w) {
  Eigen::Index dominant = 0;
  if (!(w.maxCoeff(&dominant) > 0)) return;
  const int dominant_joint = bones[dominant].joint;
  const int d = RigJointDigit(dominant_joint);
  if (d < 0 && !web) return;  // (before smoothing, Allowed() has confined the wrist's vertices)
  const bool web_side =
      web && d >= 1 && (IsProximalPhalanx(dominant_joint) || IsMetacarpal(dominant_joint));
  for (Eigen::Index b = 0; b < w.size(); ++b) {
    const int joint = bones[b].joint, e = RigJointDigit(joint);
    if (e < 0 || e == d || IsMetacarpal(joint)) continue;
    if (web_side && e >= 1 && std::abs(e - d) == 1 && IsProximalPhalanx(joint)) continue;
    w[b] = 0;
  }
}

double Cotangent(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double cross_norm) {
  return a.dot(b) / cross_norm;
}

}  // namespace

void SkinOptions::Describe(Fields& f) {
  f("heat_constant", heat_constant, "c in the bone heat H = c / d^2 (Baran & Popovic: 1)");
  f("min_weight", min_weight, "influences below this are dropped");
  f("max_influences", max_influences, "influences kept per vertex (1..4)");
  f("confine_digits", confine_digits, "phalanges weigh only vertices of their own digit");
  f("smoothing_hand_mm", smoothing_hand_mm,
    "spread of the weight smoothing across creases and webs (0: off); mm at a 185 mm hand");
}

void SkinOptions::Check() const {
  Require(heat_constant > 0, "skin.heat_constant", "> 0");
  Require(min_weight >= 0 && min_weight < 0.25, "skin.min_weight", "in [0, 0.25)");
  Require(smoothing_hand_mm >= 0 && smoothing_hand_mm <= 20, "skin.smoothing_hand_mm",
          "in [0, 20]");
  Require(max_influences >= 1 && max_influences <= kMaxInfluences, "skin.max_influences",
          "in [1, 4]");
}

Eigen::SparseMatrix<double> CotangentLaplacian(const std::vector<Eigen::Vector3f>& vertices,
                                               const std::vector<Eigen::Vector3i>& faces) {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(faces.size() * 12);
  for (const Eigen::Vector3i& f : faces) {
    const Eigen::Vector3d p[3] = {vertices[f[0]].cast<double>(), vertices[f[1]].cast<double>(),
                                  vertices[f[2]].cast<double>()};
    const double cross = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    const double scale = std::max(
        {(p[1] - p[0]).squaredNorm(), (p[2] - p[1]).squaredNorm(), (p[0] - p[2]).squaredNorm()});
    if (!(cross > 1e-12 * scale)) continue;  // zero-area face
    for (int k = 0; k < 3; ++k) {
      // The angle at corner k is opposite the edge (i, j).
      const int i = (k + 1) % 3, j = (k + 2) % 3;
      const double w = 0.5 * Cotangent(p[i] - p[k], p[j] - p[k], cross);
      triplets.emplace_back(f[i], f[j], -w);
      triplets.emplace_back(f[j], f[i], -w);
      triplets.emplace_back(f[i], f[i], w);
      triplets.emplace_back(f[j], f[j], w);
    }
  }
  Eigen::SparseMatrix<double> l(vertices.size(), vertices.size());
  l.setFromTriplets(triplets.begin(), triplets.end());
  return l;
}

Eigen::VectorXd VertexAreas(const std::vector<Eigen::Vector3f>& vertices,
                            const std::vector<Eigen::Vector3i>& faces) {
  Eigen::VectorXd area = Eigen::VectorXd::Zero(vertices.size());
  for (const Eigen::Vector3i& f : faces) {
    const double a = 0.5 * (vertices[f[1]] - vertices[f[0]])
                               .cast<double>()
                               .cross((vertices[f[2]] - vertices[f[0]]).cast<double>())
                               .norm();
    for (int k = 0; k < 3; ++k) area[f[k]] += a / 3;
  }
  return area;
}

SkinWeights ComputeSkinWeights(const TriangleMesh& mesh, const Skeleton& skeleton,
                               const SkinOptions& options, SkinSummary* summary) {
  const auto start = Clock::now();
  options.Check();
  if (mesh.faces.empty())
    throw InputError("skin: the hand mesh has no faces", "mesh/hand.ply is empty",
                     "re-run the mesh stage");
  const size_t n = mesh.vertices.size();
  const std::vector<Bone> bones = DeformingBones(skeleton);
  const int nb = static_cast<int>(bones.size());

  // Nearest visible bone of every vertex.
  const auto t_vis = Clock::now();
  const RayCaster caster(mesh.vertices, mesh.faces);
  std::vector<int> nearest_visible(n, -1), nearest_any(n, 0);
  std::vector<double> heat(n, 0.0);
  ParallelFor(0, static_cast<int>(n), [&](int v) {
    const Eigen::Vector3d p = mesh.vertices[v].cast<double>();
    std::vector<std::pair<double, int>> order(nb);
    std::vector<Eigen::Vector3d> closest(nb);
    for (int b = 0; b < nb; ++b) {
      double best = std::numeric_limits<double>::infinity();
      for (const Segment& s : bones[b].segments) {
        const Eigen::Vector3d q = ClosestPointOnSegment(p, s.a, s.b);
        const double d = (q - p).norm();
        if (d < best) best = d, closest[b] = q;
      }
      order[b] = {best, b};
    }
    std::sort(order.begin(), order.end());
    nearest_any[v] = order[0].second;
    for (const auto& [d, b] : order) {
      if (d <= 0) continue;
      Ray ray;
      ray.origin = p.cast<float>();
      ray.direction = (closest[b] - p).cast<float>();
      ray.t_near = 1e-3f;
      ray.t_far = 1 - 1e-4f;
      if (caster.Occluded(ray)) continue;
      nearest_visible[v] = b;
      heat[v] = options.heat_constant / (d * d);
      break;
    }
  });
  const double visibility_seconds = SecondsSince(t_vis);

  // (L + M H + eps M) w_b = M H p_b for all bones at once.
  const auto t_solve = Clock::now();
  const Eigen::SparseMatrix<double> laplacian = CotangentLaplacian(mesh.vertices, mesh.faces);
  const Eigen::VectorXd area = VertexAreas(mesh.vertices, mesh.faces);
  const double mean_area = std::max(area.mean(), std::numeric_limits<double>::min());
  Eigen::VectorXd diagonal(n);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, nb);
  for (size_t v = 0; v < n; ++v) {
    const double m = std::max(area[v], 1e-6 * mean_area);
    // The tiny regulariser keeps pieces of mesh that no bone sees solvable (their weights -> 0).
    diagonal[v] = m * heat[v] + 1e-9 * m / (mean_area);
    if (nearest_visible[v] >= 0) rhs(v, nearest_visible[v]) = m * heat[v];
  }
  Eigen::SparseMatrix<double> a = laplacian;
  for (size_t v = 0; v < n; ++v) a.coeffRef(v, v) += diagonal[v];
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
  if (solver.info() != Eigen::Success)
    throw Error("skin: the bone-heat system could not be factorised",
                "the mesh's Laplacian is degenerate (non-manifold or zero-area faces)",
                "check mesh/hand.ply (the mesh stage's cleanup)");
  Eigen::MatrixXd w = solver.solve(rhs);
  if (solver.info() != Eigen::Success) throw Error("skin: the bone-heat solve failed");
  const double solve_seconds = SecondsSince(t_solve);

  // Per vertex: confine (by the nearest visible bone, then by the dominant digit).
  Eigen::MatrixXd confined = Eigen::MatrixXd::Zero(n, nb);
  std::vector<int> near_of(n);
  size_t hidden = 0, fallback = 0, influences = 0;
  for (size_t v = 0; v < n; ++v) {
    const int near = nearest_visible[v] >= 0 ? nearest_visible[v] : nearest_any[v];
    near_of[v] = near;
    hidden += nearest_visible[v] < 0;
    for (int b = 0; b < nb; ++b) {
      const double wb = w(v, b);
      if (!(wb > 0)) continue;
      if (options.confine_digits && !Allowed(bones[near].joint, bones[b].joint)) continue;
      confined(v, b) = std::min(wb, 1.0);
    }
    if (options.confine_digits) ConfineToDominantDigit(bones, /*web=*/false, confined.row(v));
    const double sum = confined.row(v).sum();
    if (sum > 0) confined.row(v) /= sum;
  }
  // Smoothing: the confined weights diffused over the surface, (M + t L) W' = M W with
  // t = sigma^2 / 2 (the heat kernel's spread). It widens the transitions across the palmar
  // creases and the webs, where the bone-heat weights change within a millimetre or two and
  // linear blend skinning folds the skin into itself. Rows still sum to 1 (L 1 = 0).
  if (options.smoothing_hand_mm > 0) {
    const double sigma = options.smoothing_hand_mm * skeleton.hand_length / kReferenceHandMm;
    // The diffusion runs within a digit and across the webs between neighbouring fingers, not
    // between the thumb and the index (its vertices must not follow the index) nor elsewhere
    // between digits that touch: edges between such vertices are cut from the Laplacian.
    std::vector<int> group(n, -1);
    if (options.confine_digits)
      for (size_t v = 0; v < n; ++v) {
        Eigen::Index dominant = 0;
        if (confined.row(v).maxCoeff(&dominant) > 0)
          group[v] = RigJointDigit(bones[dominant].joint);
      }
    auto connected = [&](int u, int v) {
      const int a = group[u], b = group[v];
      return a == b || a < 0 || b < 0 || (a >= 1 && b >= 1 && std::abs(a - b) == 1);
    };
    std::vector<Eigen::Triplet<double>> kept;
    Eigen::VectorXd diagonal_kept = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < laplacian.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(laplacian, k); it; ++it) {
        const int u = static_cast<int>(it.row()), v = static_cast<int>(it.col());
        if (u == v || !connected(u, v)) continue;
        kept.emplace_back(u, v, it.value());
        diagonal_kept[u] -= it.value();
      }
    for (size_t v = 0; v < n; ++v) kept.emplace_back(v, v, diagonal_kept[v]);
    Eigen::SparseMatrix<double> s(n, n);
    s.setFromTriplets(kept.begin(), kept.end());
    s *= 0.5 * sigma * sigma;
    Eigen::VectorXd mass(n);
    for (size_t v = 0; v < n; ++v) mass[v] = std::max(area[v], 1e-6 * mean_area);
    for (size_t v = 0; v < n; ++v) s.coeffRef(v, v) += mass[v];
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> smoother(s);
    if (smoother.info() != Eigen::Success)
      throw Error("skin: the weight smoothing system could not be factorised",
                  "the mesh's Laplacian is degenerate", "check mesh/hand.ply");
    confined = smoother.solve(mass.asDiagonal() * confined);
    // Diffusion spreads a digit only across its webs: keep that, nothing further.
    if (options.confine_digits)
      for (size_t v = 0; v < n; ++v) ConfineToDominantDigit(bones, /*web=*/true, confined.row(v));
  }

  // Keep the largest, drop small ones, normalise.
  SkinWeights out;
  out.joints.assign(n, {0, 0, 0, 0});
  out.weights.assign(n, {0, 0, 0, 0});
  for (size_t v = 0; v < n; ++v) {
    const int near = near_of[v];
    std::vector<std::pair<double, int>> cand;
    for (int b = 0; b < nb; ++b)
      if (confined(v, b) > 0) cand.push_back({std::min(confined(v, b), 1.0), b});
    std::sort(cand.begin(), cand.end(), std::greater<>());
    if (cand.size() > static_cast<size_t>(options.max_influences))
      cand.resize(options.max_influences);
    double sum = 0;
    for (const auto& c : cand) sum += c.first;
    if (sum > 0) {
      std::erase_if(cand, [&](const auto& c) { return c.first / sum < options.min_weight; });
      sum = 0;
      for (const auto& c : cand) sum += c.first;
    }
    if (cand.empty() || !(sum > 1e-12)) {
      cand = {{1.0, near}};
      sum = 1;
      ++fallback;
    }
    for (size_t i = 0; i < cand.size(); ++i) {
      out.joints[v][i] = static_cast<uint8_t>(bones[cand[i].second].joint);
      out.weights[v][i] = static_cast<float>(cand[i].first / sum);
    }
    influences += cand.size();
  }

  if (summary) {
    *summary = {};
    summary->num_vertices = n;
    summary->num_bones = nb;
    summary->hidden_vertices = hidden;
    summary->fallback_vertices = fallback;
    summary->mean_influences = n ? double(influences) / n : 0;
    summary->visibility_seconds = visibility_seconds;
    summary->solve_seconds = solve_seconds;
    summary->seconds = SecondsSince(start);
    if (fallback > 0)
      summary->warnings.push_back(fmt::format(
          "{} vertices received no bone heat and were bound to their nearest bone", fallback));
    if (hidden > n / 20)
      summary->warnings.push_back(
          fmt::format("{} of {} vertices see no bone (bones outside the mesh?)", hidden, n));
    for (const std::string& s : summary->warnings) spdlog::warn("skin: {}", s);
  }
  return out;
}

std::array<Eigen::Isometry3d, kNumRigJoints> SkinningTransforms(
    const Skeleton& skeleton, const std::array<Eigen::Quaterniond, kNumRigJoints>& pose) {
  const auto posed = PosedJointTransforms(skeleton, pose);
  std::array<Eigen::Isometry3d, kNumRigJoints> out;
  for (int j = 0; j < kNumRigJoints; ++j) {
    Eigen::Isometry3d rest = Eigen::Isometry3d::Identity();
    rest.linear() = skeleton.rotation[j];
    rest.translation() = skeleton.position[j];
    out[j] = posed[j] * rest.inverse();
  }
  return out;
}

std::vector<Eigen::Vector3f> SkinVertices(
    const std::vector<Eigen::Vector3f>& vertices, const SkinWeights& weights,
    const std::array<Eigen::Isometry3d, kNumRigJoints>& skinning) {
  HR_CHECK(weights.size() == vertices.size(), "weights do not match the vertices");
  std::vector<Eigen::Vector3f> out(vertices.size());
  for (size_t v = 0; v < vertices.size(); ++v) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int i = 0; i < kMaxInfluences; ++i)
      if (weights.weights[v][i] > 0)
        p += weights.weights[v][i] * (skinning[weights.joints[v][i]] * vertices[v].cast<double>());
    out[v] = p.cast<float>();
  }
  return out;
}

std::string SerializeSkinWeights(const SkinWeights& weights) {
  HR_CHECK(weights.joints.size() == weights.weights.size(), "inconsistent skin weights");
  const uint32_t header[5] = {0x57535248u /* "HRSW" */, 1, static_cast<uint32_t>(weights.size()),
                              kMaxInfluences, kNumRigJoints};
  std::string out(sizeof(header) + weights.size() * 20, '\0');
  std::memcpy(out.data(), header, sizeof(header));
  char* p = out.data() + sizeof(header);
  for (size_t v = 0; v < weights.size(); ++v, p += 20) {
    std::memcpy(p, weights.joints[v].data(), 4);
    std::memcpy(p + 4, weights.weights[v].data(), 16);
  }
  return out;
}

SkinWeights ParseSkinWeights(std::string_view bytes) {
  uint32_t header[5];
  if (bytes.size() < sizeof(header)) throw Error("weights.bin is truncated");
  std::memcpy(header, bytes.data(), sizeof(header));
  if (header[0] != 0x57535248u || header[1] != 1)
    throw Error("weights.bin is not a handrig weight file (version 1)");
  if (header[3] != kMaxInfluences || header[4] != kNumRigJoints)
    throw Error("weights.bin has an unexpected layout", "4 influences and 25 joints expected");
  const size_t n = header[2];
  if (bytes.size() != sizeof(header) + n * 20)
    throw Error("weights.bin has the wrong size", fmt::format("{} vertices announced", n));
  SkinWeights out;
  out.joints.resize(n);
  out.weights.resize(n);
  const char* p = bytes.data() + sizeof(header);
  for (size_t v = 0; v < n; ++v, p += 20) {
    std::memcpy(out.joints[v].data(), p, 4);
    std::memcpy(out.weights[v].data(), p + 4, 16);
    for (uint8_t j : out.joints[v])
      if (j >= kNumRigJoints) throw Error("weights.bin refers to a joint that does not exist");
  }
  return out;
}

}  // namespace handrig
