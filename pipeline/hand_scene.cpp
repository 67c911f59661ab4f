#include "pipeline/hand_scene.h"

#include <fmt/format.h>

#include "handrig/core/error.h"

namespace handrig {

GltfScene MakeHandScene(const Skeleton& world_skeleton, const TriangleMesh& world_mesh,
                        const SkinWeights& weights, const HandSceneInfo& info,
                        const HandTexture& texture) {
  const bool nominal = info.scale_source == "nominal";
  HandFrame frame =
      ComputeHandFrame(world_skeleton, nominal ? ScaleSource::kNominal : ScaleSource::kMetric,
                       info.nominal_hand_length_m);
  if (!nominal) frame.scale = info.metres_per_unit;
  const Skeleton s = TransformSkeleton(world_skeleton, frame);
  const TriangleMesh m = TransformMesh(world_mesh, frame);

  GltfScene scene;
  scene.generator = "handrig " HANDRIG_VERSION;
  nlohmann::json confidence;
  for (int j = 0; j < kNumRigJoints; ++j) confidence[RigJointName(j)] = s.confidence[j];
  scene.extras = {
      {"handrig_version", HANDRIG_VERSION}, {"config_fingerprint", info.config_fingerprint},
      {"scale_source", info.scale_source},  {"hand_length_m", s.hand_length},
      {"joint_confidence", confidence},     {"rig_warnings", s.warnings}};
  scene.mesh.positions = m.vertices;
  scene.mesh.normals = m.normals;
  scene.mesh.colors = m.colors;
  scene.mesh.faces = m.faces;
  scene.mesh.joints = weights.joints;
  scene.mesh.weights = weights.weights;
  if (!texture.atlas.empty()) {
    if (texture.corner_uvs.size() != 3 * world_mesh.faces.size())
      throw Error("texture/uv.bin does not match mesh/hand.ply",
                  fmt::format("{} corner UVs for {} faces", texture.corner_uvs.size(),
                              world_mesh.faces.size()),
                  "re-run the texture stage: handrig run-pipeline -w WS --from texture");
    scene.mesh.corner_uvs = texture.corner_uvs;
    scene.base_color = texture.atlas;
  }
  for (int j = 0; j < kNumRigJoints; ++j) {
    const JointLimits& l = s.limits[j];
    scene.joints.push_back(
        {RigJointName(j),
         RigJointParent(j),
         s.rotation[j],
         s.position[j],
         {{"confidence", s.confidence[j]},
          {"source", EnumToString(s.source[j])},
          {"limits",
           {{"flexion_deg", l.flexion},
            {"extension_deg", l.extension},
            {"abduction_deg", l.abduction},
            {"axes", "flexion about -X, extension about +X, abduction about Z"}}}}});
  }
  const double t = info.animation_seconds;
  for (const auto& [name, pose] :
       {std::pair{"fist", RigPose::kFist}, {"spread", RigPose::kSpread}}) {
    const auto q = PoseRotations(s, pose);
    GltfAnimation animation{name, {0, t, 2 * t}, {}};
    for (int j = 0; j < kNumRigJoints; ++j)
      if (!RigJointIsTip(j))
        animation.tracks.push_back(
            {j, {Eigen::Quaterniond::Identity(), q[j], Eigen::Quaterniond::Identity()}});
    scene.animations.push_back(animation);
  }
  return scene;
}

}  // namespace handrig
