#pragma once
// The exported hand as plain glTF data: the rig and mesh moved into the glTF frame (DESIGN.md:
// metres, Y up, wrist at the origin, fingers +Y, palm toward +Z), the skin, the joint nodes with
// their confidence and limits, and the `fist` and `spread` animations. The asset's extras:
// handrig_version, config_fingerprint, scale_source, hand_length_m, joint_confidence and
// rig_warnings (the skeleton's: fallbacks, joints kept where detected, curled fingers), so that
// whoever opens only the glb learns what is guessed. Used by the export stage and by the tests
// that feed Blender and the glTF-Validator.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handrig/gltf/export.h"
#include "handrig/io/ply.h"
#include "handrig/rig/skeleton.h"
#include "handrig/rig/skin.h"

namespace handrig {

struct HandSceneInfo {
  double metres_per_unit = 1;           // of the skeleton's and mesh's world frame (metric)
  std::string scale_source = "metric";  // "metric" or "nominal" (keypoints3d's scale)
  // Nominal: the rig's hand length becomes this (ComputeHandFrame), not keypoints3d's scale of
  // the detected chain, which MediaPipe's wrist and tips shorten (the bench's hands came out
  // 8-10 % too large with it).
  double nominal_hand_length_m = 0.185;
  std::string config_fingerprint;       // of the export stage
  double animation_seconds = 1;         // rest -> pose time
};

// The texture stage's outputs (texture/atlas.png, texture/uv.bin); empty: untextured.
struct HandTexture {
  cv::Mat atlas;                            // CV_8UC3 BGR
  std::vector<Eigen::Vector2f> corner_uvs;  // 3 per mesh face (texture/texture.h convention)
};

// Throws Error when the texture's UVs do not match the mesh's faces.
GltfScene MakeHandScene(const Skeleton& world_skeleton, const TriangleMesh& world_mesh,
                        const SkinWeights& weights, const HandSceneInfo& info,
                        const HandTexture& texture = {});

}  // namespace handrig
