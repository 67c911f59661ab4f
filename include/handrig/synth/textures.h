#pragma once
// Procedural textures of the synthetic scene: functions of the 3D world position (metres) and a
// seed, deterministic (integer hashing, no global state). Colours are linear RGB albedos in [0, 1].
#include <Eigen/Core>
#include <cstdint>

#include "handrig/synth/hand_model.h"

namespace handrig {

uint32_t HashInts(uint32_t a, uint32_t b = 0, uint32_t c = 0, uint32_t d = 0);
float HashToUnit(uint32_t h);  // [0, 1)

// Value noise in [0, 1) with unit lattice spacing, and its fractal sum (octaves halving in size).
float ValueNoise(const Eigen::Vector3f& p, uint32_t seed);
float FractalNoise(const Eigen::Vector3f& p, uint32_t seed, int octaves);

Eigen::Vector3f SrgbToLinear(const Eigen::Vector3f& srgb);

// A newspaper lying on the table: columns of glyph-like ink blocks, headlines and photograph-like
// patches on off-white paper. (u, v): position on the paper in metres, origin at its corner.
struct Newspaper {
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();  // world (x, y) of the paper's centre
  float angle = 0;                                   // rotation about z, radians
  Eigen::Vector2f size = {0.58f, 0.42f};             // metres
  uint32_t seed = 0;

  bool Covers(const Eigen::Vector3f& world) const;
  Eigen::Vector3f Albedo(const Eigen::Vector3f& world) const;
};

Eigen::Vector3f WoodAlbedo(const Eigen::Vector3f& world, uint32_t seed);
Eigen::Vector3f WallAlbedo(const Eigen::Vector3f& world, uint32_t seed);   // paint and posters
Eigen::Vector3f FloorAlbedo(const Eigen::Vector3f& world, uint32_t seed);  // planks
Eigen::Vector3f FabricAlbedo(const Eigen::Vector3f& world, const Eigen::Vector3f& base,
                             uint32_t seed);

// Skin: a tone chosen by the seed among realistic ones, with pores, redness variation, knuckle
// wrinkles, palmar creases and pink nails placed from the hand's skeleton.
struct SkinMaterial {
  Eigen::Vector3f albedo;
  float specular;  // Blinn-Phong weight (nails are glossier)
};

class SkinTexture {
 public:
  SkinTexture(const HandModel& hand, uint32_t seed);
  SkinMaterial At(const Eigen::Vector3f& world) const;
  const Eigen::Vector3f& base_tone() const { return base_; }

 private:
  float KnuckleDarkening(const Eigen::Vector3f& p) const;
  bool NailAt(const Eigen::Vector3f& p, float* free_edge) const;
  const HandModel* hand_;
  Eigen::Vector3f base_;
  uint32_t seed_;
};

}  // namespace handrig
