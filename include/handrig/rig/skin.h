#pragma once
// Skin weights by bone heat (Baran & Popovic 2007, "Automatic rigging and animation of 3D
// characters", the method behind Blender's automatic weights).
//
// For every deforming bone b, solve (-Delta + H) w_b = H p_b on the mesh: Delta the cotangent
// Laplacian, H_v = heat_constant / d_v^2 with d_v the distance from vertex v to its nearest bone
// that is visible from v (the segment from v to the bone's closest point does not cross the
// surface; embree), p_b,v = 1 when b is that bone. In symmetric form (L + M H) w_b = M H p_b with
// L the cotangent stiffness matrix and M the lumped (barycentric) vertex areas: one sparse LDLT
// factorisation, one solve per bone. Then per vertex: negative weights clamped, digits confined
// (below), normalised; the weights smoothed (below); the 4 largest kept, those under min_weight
// dropped, normalised.
//
// Digit confinement ("no finger drives its neighbour"): with the vertex's nearest visible bone
//   a phalanx of digit d -> only bones of digit d and the wrist may weigh it;
//   a metacarpal of digit d -> the wrist, all metacarpals and the phalanges of digit d;
//   the wrist -> the wrist and the metacarpals;
// and then, when the largest remaining weight belongs to a bone of digit d, the phalanges of other
// digits are dropped too.
// (The thumb's metacarpal is its first bone, as in OpenXR.)
//
// Smoothing: bone heat switches from one bone to the next within a millimetre or two at a
// joint's palmar crease and at the web between two fingers, and linear blend skinning folds the
// skin into itself there (measured on the generator's hand at 45 degrees of MCP flexion: 25-80
// folded edges per finger). The confined weights are diffused over the surface,
// (M + t L) W' = M W with t = sigma^2 / 2, sigma = smoothing_hand_mm (one more LDLT): the
// transitions widen to several millimetres, the rows still sum to 1. Then the confinement is
// applied again by the dominant bone, except that a vertex dominated by a finger's proximal
// phalanx or metacarpal keeps weight of the neighbouring finger's proximal phalanx (the web's
// skin follows both fingers); the thumb and the wrist's vertices never take another digit's
// phalanges.
//
// A vertex whose heat leaves it with no
// weight (a piece of mesh no bone sees) gets weight 1 on its nearest bone: no vertex is unweighted.
//
// Deforming bones are the 20 rig joints that have a child (not the tips); bone j is the segment
// joint j -> its child; the wrist's bone is the union of its segments to its 5 children.
// Weights are invariant to the mesh's units and to rigid motion.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/io/ply.h"
#include "handrig/rig/skeleton.h"

namespace handrig {

inline constexpr int kMaxInfluences = 4;

// Per vertex, up to 4 (rig joint, weight) pairs: weights sorted descending, in [0, 1], summing to
// 1 (float rounding); unused slots have joint 0 and weight 0.
struct SkinWeights {
  std::vector<std::array<uint8_t, kMaxInfluences>> joints;
  std::vector<std::array<float, kMaxInfluences>> weights;

  size_t size() const { return joints.size(); }
};

struct SkinOptions {
  double heat_constant = 1.0;    // c in H = c / d^2 (Baran & Popovic use 1)
  double min_weight = 0.01;      // influences below this (after normalising) are dropped
  int max_influences = 4;        // kept per vertex, 1..4
  bool confine_digits = true;    // phalanges weigh only vertices of their own digit (see header)
  double smoothing_hand_mm = 4;  // weight smoothing spread across creases and webs (see header)

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming the bad option
};

struct SkinSummary {
  size_t num_vertices = 0;
  int num_bones = 0;
  size_t hidden_vertices = 0;    // no bone visible: weighted by diffusion from neighbours only
  size_t fallback_vertices = 0;  // no heat reached them: weight 1 on the nearest bone
  double mean_influences = 0;
  double seconds = 0, solve_seconds = 0, visibility_seconds = 0;
  std::vector<std::string> warnings;
};

// Throws InputError when the mesh has no faces or options are bad; Error when the factorisation
// fails.
SkinWeights ComputeSkinWeights(const TriangleMesh& mesh, const Skeleton& skeleton,
                               const SkinOptions& options, SkinSummary* summary = nullptr);

// The cotangent stiffness matrix L (n x n, symmetric positive semi-definite, rows sum to 0):
// L_ij = -(cot a_ij + cot b_ij) / 2 for an edge ij with opposite angles a, b, L_ii = -sum_j L_ij.
// Zero-area faces are skipped. Then -Delta = M^-1 L.
Eigen::SparseMatrix<double> CotangentLaplacian(const std::vector<Eigen::Vector3f>& vertices,
                                               const std::vector<Eigen::Vector3i>& faces);
// Lumped mass: a third of the area of every face around each vertex.
Eigen::VectorXd VertexAreas(const std::vector<Eigen::Vector3f>& vertices,
                            const std::vector<Eigen::Vector3i>& faces);

// Linear blend skinning: v' = sum_i w_i T_i v with T_j = posed_j * rest_j^-1.
std::vector<Eigen::Vector3f> SkinVertices(
    const std::vector<Eigen::Vector3f>& vertices, const SkinWeights& weights,
    const std::array<Eigen::Isometry3d, kNumRigJoints>& skinning);
// posed_j * rest_j^-1 for PosedJointTransforms(skeleton, pose).
std::array<Eigen::Isometry3d, kNumRigJoints> SkinningTransforms(
    const Skeleton& skeleton, const std::array<Eigen::Quaterniond, kNumRigJoints>& pose);

// rig/weights.bin, little-endian:
//   offset 0   char[4]  "HRSW"
//          4   uint32   version = 1
//          8   uint32   num_vertices N (the mesh's vertex order)
//          12  uint32   influences per vertex = 4
//          16  uint32   num_joints = 25 (joint indices are rig joints, skeleton.h order)
//          20  N records of 20 bytes: uint8 joint[4], float32 weight[4]
// ParseSkinWeights throws Error on a wrong magic/version/size or an out-of-range joint.
std::string SerializeSkinWeights(const SkinWeights& weights);
SkinWeights ParseSkinWeights(std::string_view bytes);

}  // namespace handrig
