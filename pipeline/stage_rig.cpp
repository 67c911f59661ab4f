// The rig stages: the skeleton inside the mesh, bone-heat skin weights, and the glb export.
#include <opencv2/imgcodecs.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/gltf/export.h"
#include "handrig/io/hand_joints3d.h"
#include "handrig/io/ply.h"
#include "handrig/rig/skeleton.h"
#include "handrig/rig/skin.h"
#include "handrig/texture/texture.h"
#include "pipeline/hand_scene.h"
#include "pipeline/stages.h"

namespace handrig {

StageResult RunSkeletonStage(StageContext& ctx) {
  const TriangleMesh mesh = ReadPlyMesh(ctx.In("mesh/hand.ply"));
  const HandJoints3d joints = HandJoints3dFromJson(ReadJson(ctx.In("keypoints/joints3d.json")));
  SkeletonSummary summary;
  const Skeleton skeleton = BuildRigSkeleton(joints, mesh, ctx.config->skeleton, &summary);
  WriteJson(ctx.Out("rig/skeleton.json"), SkeletonToJson(skeleton));

  StageResult result;
  result.summary = {{"centred", summary.num_centred},
                    {"anatomical", summary.num_anatomical},
                    {"detected_kept", summary.num_detected_kept},
                    {"mean_shift", summary.mean_shift},
                    {"max_shift", summary.max_shift},
                    {"max_outside_fraction", summary.max_outside_fraction},
                    {"hand_length", summary.hand_length},
                    {"warnings", summary.warnings}};
  result.line = fmt::format("{} joints centred in the mesh, {} placed anatomically, {} warnings",
                            summary.num_centred, summary.num_anatomical, summary.warnings.size());
  return result;
}

StageResult RunSkinStage(StageContext& ctx) {
  const TriangleMesh mesh = ReadPlyMesh(ctx.In("mesh/hand.ply"));
  const Skeleton skeleton = SkeletonFromJson(ReadJson(ctx.In("rig/skeleton.json")));
  SkinSummary summary;
  const SkinWeights weights = ComputeSkinWeights(mesh, skeleton, ctx.config->skin, &summary);
  WriteFileAtomic(ctx.Out("rig/weights.bin"), SerializeSkinWeights(weights));

  StageResult result;
  result.summary = {{"vertices", summary.num_vertices},
                    {"bones", summary.num_bones},
                    {"hidden_vertices", summary.hidden_vertices},
                    {"fallback_vertices", summary.fallback_vertices},
                    {"mean_influences", summary.mean_influences},
                    {"warnings", summary.warnings}};
  result.line = fmt::format("{} vertices weighted over {} bones, {:.1f} influences on average",
                            summary.num_vertices, summary.num_bones, summary.mean_influences);
  return result;
}

StageResult RunExportStage(StageContext& ctx) {
  const ExportOptions& options = ctx.config->export_;
  const TriangleMesh mesh = ReadPlyMesh(ctx.In("mesh/hand.ply"));
  const Skeleton skeleton = SkeletonFromJson(ReadJson(ctx.In("rig/skeleton.json")));
  const SkinWeights weights = ParseSkinWeights(ReadFile(ctx.In("rig/weights.bin")));
  if (weights.joints.size() != mesh.vertices.size())
    throw Error("rig/weights.bin does not match mesh/hand.ply",
                fmt::format("{} weighted vertices, {} mesh vertices", weights.joints.size(),
                            mesh.vertices.size()),
                "re-run the skin stage: handrig run-pipeline -w WS --from skin");
  const nlohmann::json joints = ReadJson(ctx.In("keypoints/joints3d.json"));
  HandSceneInfo info;
  info.metres_per_unit = joints.at("metres_per_unit").get<double>();
  info.scale_source = joints.at("scale_source").get<std::string>();
  info.nominal_hand_length_m = ctx.config->keypoints3d.nominal_hand_length_m;
  info.config_fingerprint = ctx.fingerprint;
  info.animation_seconds = options.animation_seconds;
  HandTexture texture;
  texture.atlas = cv::imread(ctx.In("texture/atlas.png").string(), cv::IMREAD_COLOR);
  if (texture.atlas.empty())
    throw Error("export: cannot read texture/atlas.png", "missing or not a PNG image",
                "re-run the texture stage: handrig run-pipeline -w WS --from texture");
  texture.corner_uvs = ParseCornerUvs(ReadFile(ctx.In("texture/uv.bin")));
  const GltfScene scene = MakeHandScene(skeleton, mesh, weights, info, texture);

  const std::string glb = WriteGlb(scene);
  WriteFileAtomic(ctx.Out("out/hand.glb"), glb);
  if (options.write_obj) {
    const ObjFiles obj = WriteObj(scene, "hand.mtl", "hand_atlas.png");
    WriteFileAtomic(ctx.Out("out/hand.obj"), obj.obj);
    WriteFileAtomic(ctx.Out("out/hand.mtl"), obj.mtl);
    std::vector<uchar> png;
    if (!cv::imencode(".png", texture.atlas, png))
      throw Error("export: the atlas could not be encoded as PNG");
    WriteFileAtomic(ctx.Out("out/hand_atlas.png"), std::string(png.begin(), png.end()));
  }
  StageResult result;
  result.summary = {{"glb_bytes", glb.size()},
                    {"vertices", scene.mesh.positions.size()},
                    {"faces", scene.mesh.faces.size()},
                    {"joints", scene.joints.size()},
                    {"animations", scene.animations.size()},
                    {"scale_source", info.scale_source}};
  result.line =
      fmt::format("out/hand.glb: {:.1f} MB, {} faces, {} joints, {} animations", glb.size() / 1e6,
                  scene.mesh.faces.size(), scene.joints.size(), scene.animations.size());
  return result;
}

}  // namespace handrig
