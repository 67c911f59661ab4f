#include "handrig/synth/textures.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace handrig {

namespace {

constexpr float kTwoPi = 2 * std::numbers::pi_v<float>;

float Smooth(float t) { return t * t * (3 - 2 * t); }
float Lerp(float a, float b, float t) { return a + (b - a) * t; }
Eigen::Vector3f Mix(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  return a + (b - a) * t;
}
float Clamp01(float x) { return std::clamp(x, 0.0f, 1.0f); }
uint32_t Cell(float x) { return static_cast<uint32_t>(static_cast<int32_t>(std::floor(x))); }

Eigen::Vector3f Srgb(int r, int g, int b) {
  return SrgbToLinear(Eigen::Vector3f(r, g, b) / 255.0f);
}

// Realistic skin tones (sRGB), light to dark.
const int kSkinTones[][3] = {{232, 190, 172}, {224, 172, 150}, {210, 158, 128}, {198, 140, 110},
                             {170, 114, 86},  {138, 90, 66},   {108, 70, 52}};

}  // namespace

uint32_t HashInts(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
  uint32_t h = 0x9E3779B9u ^ a;
  for (uint32_t x : {b, c, d}) {
    h ^= x + 0x7F4A7C15u + (h << 6) + (h >> 2);
    h *= 0x85EBCA6Bu;
    h ^= h >> 13;
  }
  h *= 0xC2B2AE35u;
  return h ^ (h >> 16);
}

float HashToUnit(uint32_t h) { return (h >> 8) * (1.0f / 16777216.0f); }

namespace {

// A cheap lattice hash for value noise (two multiply-xorshift rounds).
uint32_t LatticeHash(uint32_t x, uint32_t y, uint32_t z, uint32_t seed) {
  uint32_t h = x * 0x8DA6B343u ^ y * 0xD8163841u ^ z * 0xCB1AB31Fu ^ seed * 0x165667B1u;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  return h ^ (h >> 15);
}

}  // namespace

float ValueNoise(const Eigen::Vector3f& p, uint32_t seed) {
  const float fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const uint32_t ix = Cell(fx), iy = Cell(fy), iz = Cell(fz);
  const float tx = Smooth(p.x() - fx), ty = Smooth(p.y() - fy), tz = Smooth(p.z() - fz);
  float c[2][2][2];
  for (uint32_t dz = 0; dz < 2; ++dz)
    for (uint32_t dy = 0; dy < 2; ++dy)
      for (uint32_t dx = 0; dx < 2; ++dx)
        c[dz][dy][dx] = HashToUnit(LatticeHash(ix + dx, iy + dy, iz + dz, seed));
  const float y0 = Lerp(Lerp(c[0][0][0], c[0][0][1], tx), Lerp(c[0][1][0], c[0][1][1], tx), ty);
  const float y1 = Lerp(Lerp(c[1][0][0], c[1][0][1], tx), Lerp(c[1][1][0], c[1][1][1], tx), ty);
  return Lerp(y0, y1, tz);
}

float FractalNoise(const Eigen::Vector3f& p, uint32_t seed, int octaves) {
  float sum = 0, weight = 0, amplitude = 1;
  Eigen::Vector3f q = p;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * ValueNoise(q, seed + 101 * o);
    weight += amplitude;
    amplitude *= 0.5f;
    q = 2.03f * q + Eigen::Vector3f(17.1f, 3.7f, 9.3f);
  }
  return sum / weight;
}

Eigen::Vector3f SrgbToLinear(const Eigen::Vector3f& srgb) {
  return srgb.unaryExpr(
      [](float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); });
}

// ---------------------------------------------------------------------------------------------
// Newspaper

namespace {

constexpr float kMargin = 0.014f, kGutter = 0.005f;
constexpr int kColumns = 6;
constexpr float kBlockHeight = 0.055f;  // layout blocks within a column
constexpr float kLinePitch = 0.0036f;   // body text
constexpr float kGlyphWidth = 0.0019f;

// Ink coverage of a glyph-like mark at (x, y) in a cell grid of the given pitch: 3x4 random
// sub-blocks, with word gaps.
float GlyphInk(float x, float y, float pitch_x, float pitch_y, float ink_height, uint32_t seed) {
  const float line = std::floor(y / pitch_y);
  const float in_line = y / pitch_y - line;
  if (in_line > ink_height) return 0;
  const float glyph = std::floor(x / pitch_x);
  const uint32_t h = HashInts(Cell(glyph), Cell(line), seed);
  if (HashToUnit(h) < 0.17f) return 0;  // space between words
  const float gx = x / pitch_x - glyph;
  if (gx > 0.82f) return 0;  // letter spacing
  const int sx = std::min(2, static_cast<int>(gx / 0.82f * 3));
  const int sy = std::min(3, static_cast<int>(in_line / ink_height * 4));
  return ((HashInts(h, sx, sy) >> 7) & 1) ? 1.0f : 0.0f;
}

Eigen::Vector3f PhotoPatch(float u, float v, uint32_t seed) {
  const Eigen::Vector3f p(u * 60, v * 60, 0.37f * (seed % 1024));
  const float big = FractalNoise(p, seed, 3);
  const float detail = ValueNoise(p * 7, seed + 7);
  const Eigen::Vector3f tint(ValueNoise(p * 0.7f, seed + 11), ValueNoise(p * 0.7f, seed + 12),
                             ValueNoise(p * 0.7f, seed + 13));
  const float grey = Clamp01(1.7f * (big - 0.5f) + 0.5f + 0.3f * (detail - 0.5f));
  return Mix(Eigen::Vector3f::Constant(grey), grey * 1.6f * tint, 0.35f).cwiseMax(0.02f);
}

}  // namespace

bool Newspaper::Covers(const Eigen::Vector3f& world) const {
  const float c = std::cos(angle), s = std::sin(angle);
  const Eigen::Vector2f d = world.head<2>() - centre;
  const float u = c * d.x() + s * d.y(), v = -s * d.x() + c * d.y();
  return std::abs(u) < 0.5f * size.x() && std::abs(v) < 0.5f * size.y();
}

Eigen::Vector3f Newspaper::Albedo(const Eigen::Vector3f& world) const {
  const float c = std::cos(angle), s = std::sin(angle);
  const Eigen::Vector2f d = world.head<2>() - centre;
  const float u = c * d.x() + s * d.y() + 0.5f * size.x();
  const float v = -s * d.x() + c * d.y() + 0.5f * size.y();
  static const Eigen::Vector3f kPaper = Srgb(236, 232, 220), kInk = Srgb(38, 36, 40);
  const Eigen::Vector3f paper =
      kPaper * (0.96f + 0.06f * ValueNoise(Eigen::Vector3f(u, v, 0) * 2500, seed));
  const Eigen::Vector3f& ink = kInk;
  const float column_width = (size.x() - 2 * kMargin - (kColumns - 1) * kGutter) / kColumns;
  const float x = u - kMargin, y = v - kMargin;
  if (x < 0 || y < 0 || u > size.x() - kMargin || v > size.y() - kMargin) return paper;
  const int column = static_cast<int>(x / (column_width + kGutter));
  const float cx = x - column * (column_width + kGutter);
  if (cx > column_width) return paper;  // gutter
  const int block = static_cast<int>(y / kBlockHeight);
  const float by = y - block * kBlockHeight;
  const uint32_t kind = HashInts(column, block, seed, 77) % 8;
  if (kind < 2 && by < kBlockHeight - 0.004f)
    return PhotoPatch(cx, by, HashInts(column, block, seed));
  if (kind == 2 && by < 0.012f)
    return Mix(paper, ink, GlyphInk(cx, by, 0.0052f, 0.012f, 0.7f, seed + column * 31 + block));
  return Mix(paper, ink, 0.9f * GlyphInk(cx, by, kGlyphWidth, kLinePitch, 0.62f, seed + column));
}

// ---------------------------------------------------------------------------------------------
// Room and table

Eigen::Vector3f WoodAlbedo(const Eigen::Vector3f& p, uint32_t seed) {
  const float warp = FractalNoise(Eigen::Vector3f(p.x() * 3, p.y() * 40, 0), seed, 2);
  const float grain = 0.5f + 0.5f * std::sin(kTwoPi * (p.y() * 260 + 6 * warp));
  const float fine = ValueNoise(Eigen::Vector3f(p.x() * 30, p.y() * 900, 1), seed + 3);
  const float plank = HashToUnit(HashInts(Cell(p.y() / 0.14f), seed, 5));
  static const Eigen::Vector3f light = Srgb(176, 128, 84), dark = Srgb(112, 72, 42);
  return Mix(light, dark, Clamp01(0.35f * grain + 0.3f * fine + 0.35f * plank));
}

Eigen::Vector3f WallAlbedo(const Eigen::Vector3f& p, uint32_t seed) {
  static const Eigen::Vector3f kPaint = Srgb(205, 200, 188);
  const Eigen::Vector3f paint = kPaint * (0.9f + 0.15f * FractalNoise(p * 6, seed + 21, 2));
  // Posters and pictures on a 0.9 m lattice (in the wall's two in-plane coordinates).
  const float a = std::abs(p.x()) > std::abs(p.y()) ? p.y() : p.x();
  const float b = p.z();
  const uint32_t cell = HashInts(Cell(a / 0.9f), Cell(b / 0.9f), seed, 23);
  if (HashToUnit(cell) > 0.55f) return paint;
  const float ua = a / 0.9f - std::floor(a / 0.9f), ub = b / 0.9f - std::floor(b / 0.9f);
  if (ua < 0.15f || ua > 0.85f || ub < 0.2f || ub > 0.8f) return paint;
  const Eigen::Vector3f colour(HashToUnit(cell * 3 + 1), HashToUnit(cell * 5 + 2),
                               HashToUnit(cell * 7 + 3));
  const float pattern = FractalNoise(Eigen::Vector3f(ua * 12, ub * 12, cell % 97), cell, 2);
  const Eigen::Vector3f srgb = Mix(colour, Eigen::Vector3f::Constant(pattern), 0.5f);
  return srgb.cwiseProduct(srgb);  // ~ sRGB to linear, cheaply
}

Eigen::Vector3f FloorAlbedo(const Eigen::Vector3f& p, uint32_t seed) {
  return 0.6f * WoodAlbedo(Eigen::Vector3f(p.y(), p.x(), p.z()), seed + 41);
}

Eigen::Vector3f FabricAlbedo(const Eigen::Vector3f& p, const Eigen::Vector3f& base, uint32_t seed) {
  const float knit = 0.5f + 0.5f * std::sin(kTwoPi * p.x() * 700) * std::sin(kTwoPi * p.y() * 500);
  const float blotch = FractalNoise(p * 80, seed + 51, 3);
  return base * (0.75f + 0.2f * knit + 0.25f * blotch);
}

// ---------------------------------------------------------------------------------------------
// Skin

SkinTexture::SkinTexture(const HandModel& hand, uint32_t seed) : hand_(&hand), seed_(seed) {
  constexpr int kNumTones = sizeof(kSkinTones) / sizeof(kSkinTones[0]);
  const uint32_t h = HashInts(seed, 61);
  const float t = HashToUnit(h) * (kNumTones - 1);
  const int i = std::min(static_cast<int>(t), kNumTones - 2);
  Eigen::Vector3f a(kSkinTones[i][0], kSkinTones[i][1], kSkinTones[i][2]);
  Eigen::Vector3f b(kSkinTones[i + 1][0], kSkinTones[i + 1][1], kSkinTones[i + 1][2]);
  base_ = SrgbToLinear(Mix(a, b, t - i) / 255.0f);
}

float SkinTexture::KnuckleDarkening(const Eigen::Vector3f& p) const {
  float darkening = 0;
  for (int joint = 1; joint < kNumHandJoints; ++joint) {
    if (IsTipJoint(joint) || joint == DigitJoint(0, 0)) continue;
    const Eigen::Vector3f centre = hand_->joints[joint].cast<float>();
    const float radius = static_cast<float>(hand_->radius[joint]);
    const Eigen::Vector3f d = p - centre;
    if (d.squaredNorm() > 2.5f * radius * radius) continue;
    const Eigen::Vector3f axis =
        (hand_->joints[joint + 1] - hand_->joints[joint - (joint % 4 == 1 ? 0 : 1)])
            .normalized()
            .cast<float>();
    const Eigen::Vector3f dorsal = hand_->dorsal[joint + 1].cast<float>();
    const float along = d.dot(axis);
    const float around = (d - along * axis).normalized().dot(dorsal);
    const float s = along / radius;
    if (around > 0.2f) {  // dorsal wrinkles: a few wavy lines across the knuckle
      const float lines =
          std::pow(0.5f + 0.5f * std::cos(kTwoPi * (s * 3.2f + 0.3f * around)), 6.0f);
      darkening += (around - 0.2f) * std::exp(-s * s * 1.6f) * (0.35f + 0.65f * lines) * 0.32f;
    } else if (around < -0.5f) {  // palmar flexion crease
      darkening += std::exp(-std::pow((s + 0.15f) * 14, 2.0f)) * 0.45f;
    }
  }
  return std::min(darkening, 0.5f);
}

bool SkinTexture::NailAt(const Eigen::Vector3f& p, float* free_edge) const {
  for (int digit = 0; digit < kNumDigits; ++digit) {
    const int tip = DigitJoint(digit, 3);
    const Eigen::Vector3f a = hand_->joints[tip - 1].cast<float>();
    const Eigen::Vector3f b = hand_->joints[tip].cast<float>();
    const Eigen::Vector3f axis = (b - a).normalized();
    const float length = (b - a).norm();
    const Eigen::Vector3f d = p - a;
    const float along = d.dot(axis) / length;
    if (along < 0.42f || along > 1.08f) continue;
    const Eigen::Vector3f radial = d - d.dot(axis) * axis;
    if (radial.norm() > 1.6f * hand_->radius[tip]) continue;
    const float around = radial.normalized().dot(hand_->dorsal[tip].cast<float>());
    const float half_width = 0.55f + 0.3f * std::clamp((along - 0.42f) * 4, 0.0f, 1.0f);
    if (around < 1 - half_width) continue;
    *free_edge = along > 0.97f ? 1.0f : 0.0f;
    return true;
  }
  return false;
}

SkinMaterial SkinTexture::At(const Eigen::Vector3f& p) const {
  float free_edge = 0;
  if (NailAt(p, &free_edge)) {
    const Eigen::Vector3f pink = base_.cwiseProduct(Eigen::Vector3f(1.05f, 0.8f, 0.84f)) +
                                 Eigen::Vector3f(0.06f, 0.03f, 0.03f);
    static const Eigen::Vector3f kFreeEdge = Srgb(232, 220, 206);
    return {Mix(pink, kFreeEdge, 0.6f * free_edge), 0.12f};
  }
  const Eigen::Vector3f q = p * 1000;  // millimetres
  const float pores = ValueNoise(q * 2.8f, seed_ + 1);
  const float mottling = FractalNoise(q * 0.09f, seed_ + 2, 3);
  const float redness = Clamp01(1.8f * (FractalNoise(q * 0.05f, seed_ + 3, 2) - 0.45f));
  Eigen::Vector3f albedo = base_ * (0.93f + 0.1f * pores) * (0.92f + 0.16f * mottling);
  albedo = Mix(albedo, albedo.cwiseProduct(Eigen::Vector3f(1.08f, 0.86f, 0.86f)), redness);
  const float crease = KnuckleDarkening(p);
  albedo = albedo.cwiseProduct(Eigen::Vector3f(1 - 0.8f * crease, 1 - crease, 1 - crease));
  return {albedo, 0.045f};
}

}  // namespace handrig
