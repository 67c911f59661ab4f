// TextureOptions, the held-out views and the uv.bin format.
#include <fmt/format.h>

#include <cstring>

#include "handrig/core/error.h"
#include "handrig/texture/texture.h"

namespace handrig {

void TextureOptions::Describe(Fields& f) {
  f("atlas_size", atlas_size,
    "largest atlas side, texels (power of two; smaller when it suffices)");
  f("holdout_every", holdout_every, "every k-th view (by name) is not used, for eval; 0: none");
  f("texels_per_pixel", texels_per_pixel, "texel density relative to the photo's pixels");
  f("max_view_angle_deg", max_view_angle_deg, "views more oblique to a face are not used, deg");
  f("mask_dilation_px", mask_dilation_px, "hand mask growth before testing face centroids, px");
  f("silhouette_margin_faces", silhouette_margin_faces,
    "faces this close to a view's mask border (in their projected edge lengths) take that view "
    "only when no view sees them farther inside; 0: off");
  f("smoothness", smoothness,
    "cost per mean-length mesh edge between faces of different views (in median-face data units)");
  f("seam_colour_weight", seam_colour_weight,
    "a seam edge costs 1 + this times the views' colour difference along it (grey levels)");
  f("expansion_cycles", expansion_cycles, "view labelling: alpha-expansion cycles at most");
  f("min_chart_faces", min_chart_faces,
    "charts with fewer faces take a neighbouring chart's view when it sees them all");
  f("outlier_min_distance", outlier_min_distance,
    "colour distance (RGB 0..1) from the median never called an outlier");
  f("outlier_mad_factor", outlier_mad_factor, "outlier views: farther than this many MADs");
  f("seam_blend_rings", seam_blend_rings,
    "local seam blend: the views of a seam's faces blend over this many vertex rings; 0: off");
  f("padding_px", padding_px, "real image pixels kept around each chart, px");
  f("level_seams", level_seams, "global seam levelling of colour differences between photos");
  f("level_smoothness", level_smoothness, "weight of the in-chart smoothness of the levelling");
}

void TextureOptions::Check() const {
  Require(atlas_size >= 64 && atlas_size <= 16384 && (atlas_size & (atlas_size - 1)) == 0,
          "texture.atlas_size", "a power of two in [64, 16384]");
  Require(holdout_every >= 0 && holdout_every != 1, "texture.holdout_every",
          ">= 2 (every k-th view held out) or 0 (none)");
  Require(texels_per_pixel > 0 && texels_per_pixel <= 4, "texture.texels_per_pixel", "in (0, 4]");
  Require(max_view_angle_deg > 0 && max_view_angle_deg < 90, "texture.max_view_angle_deg",
          "in (0, 90)");
  Require(mask_dilation_px >= 0 && mask_dilation_px <= 100, "texture.mask_dilation_px",
          "in [0, 100]");
  Require(silhouette_margin_faces >= 0 && silhouette_margin_faces <= 20,
          "texture.silhouette_margin_faces", "in [0, 20]");
  Require(smoothness >= 0, "texture.smoothness", ">= 0");
  Require(seam_colour_weight >= 0, "texture.seam_colour_weight", ">= 0");
  Require(expansion_cycles >= 0 && expansion_cycles <= 100, "texture.expansion_cycles",
          "in [0, 100]");
  Require(min_chart_faces >= 0, "texture.min_chart_faces", ">= 0");
  Require(outlier_min_distance > 0, "texture.outlier_min_distance", "> 0");
  Require(outlier_mad_factor > 0, "texture.outlier_mad_factor", "> 0");
  Require(seam_blend_rings >= 0 && seam_blend_rings <= 10, "texture.seam_blend_rings",
          "in [0, 10]");
  Require(padding_px >= 1 && padding_px <= 32, "texture.padding_px", "in [1, 32]");
  Require(level_smoothness > 0, "texture.level_smoothness", "> 0");
}

bool IsHeldOutView(int index_in_name_order, int holdout_every) {
  return holdout_every > 0 && index_in_name_order % holdout_every == holdout_every - 1;
}

namespace {
constexpr char kMagic[4] = {'H', 'R', 'U', 'V'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 4 + 4 + 8;
}  // namespace

std::string SerializeCornerUvs(const std::vector<Eigen::Vector2f>& corner_uvs) {
  HR_CHECK(corner_uvs.size() % 3 == 0, "corner UVs come in threes");
  const uint64_t num_faces = corner_uvs.size() / 3;
  std::string bytes(kHeaderBytes + corner_uvs.size() * 2 * sizeof(float), '\0');
  std::memcpy(bytes.data(), kMagic, 4);
  std::memcpy(bytes.data() + 4, &kVersion, 4);
  std::memcpy(bytes.data() + 8, &num_faces, 8);
  float* out = reinterpret_cast<float*>(bytes.data() + kHeaderBytes);
  for (const Eigen::Vector2f& uv : corner_uvs) {
    *out++ = uv.x();
    *out++ = uv.y();
  }
  return bytes;
}

std::vector<Eigen::Vector2f> ParseCornerUvs(const std::string& bytes) {
  const std::string hint = "re-run the texture stage: handrig run-stage texture -w WS";
  if (bytes.size() < kHeaderBytes || std::memcmp(bytes.data(), kMagic, 4) != 0)
    throw Error("texture/uv.bin is not a handrig UV file", "no HRUV header", hint);
  uint32_t version = 0;
  uint64_t num_faces = 0;
  std::memcpy(&version, bytes.data() + 4, 4);
  std::memcpy(&num_faces, bytes.data() + 8, 8);
  if (version != kVersion)
    throw Error("texture/uv.bin has an unknown version",
                fmt::format("version {}, expected {}", version, kVersion), hint);
  if (num_faces > (bytes.size() - kHeaderBytes) / (6 * sizeof(float)) ||
      bytes.size() != kHeaderBytes + num_faces * 6 * sizeof(float))
    throw Error("texture/uv.bin is truncated or too long",
                fmt::format("{} bytes for {} faces", bytes.size(), num_faces), hint);
  std::vector<Eigen::Vector2f> uvs(num_faces * 3);
  const char* in = bytes.data() + kHeaderBytes;
  for (Eigen::Vector2f& uv : uvs) {
    float u = 0, v = 0;
    std::memcpy(&u, in, 4);
    std::memcpy(&v, in + 4, 4);
    in += 8;
    uv = {u, v};
  }
  return uvs;
}

}  // namespace handrig
