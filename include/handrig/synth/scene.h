#pragma once
// The synthetic scene: the hand (synth/hand_model.h) palm down on a table with a newspaper, a
// sleeve over the forearm stub, in a room (walls with posters, a plank floor), lit by a soft key
// light with shadows, a fill light and a sky/bounce hemisphere.
//
// World frame as in synth/hand_model.h: metres, z up, table top z = 0, hand around the origin with
// fingers along +y. The room spans x in [-2.2, 2.2], y in [-2, 2.6], z in [-0.75, 1.7] (floor to
// ceiling); the table top x in [-0.7, 0.7], y in [-0.45, 0.55].
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <vector>

#include "handrig/geometry/raycast.h"
#include "handrig/synth/hand_model.h"
#include "handrig/synth/textures.h"

namespace handrig {

// RayHit::geometry_id of the scene's surfaces.
enum class SceneSurface : uint32_t {
  kHand = 0,
  kTable = 1,
  kSleeve = 2,
  kRoom = 3,
  kOtherHand = 4  // a second hand (not the one scanned: not in the masks or the GT)
};

struct Lighting {
  Eigen::Vector3f key_direction;  // unit, toward the light
  Eigen::Vector3f key_colour;
  float key_angular_radius;  // radians: soft shadows
  Eigen::Vector3f fill_direction, fill_colour;
  Eigen::Vector3f sky_colour, ground_colour;  // hemisphere light from +z / -z
};

class SynthScene {
 public:
  // `other_hand`: a second hand somewhere on the table, with its own sleeve (optional).
  // `hand_in_scene` false: neither `hand` nor its sleeve is in the scene (it still sets where the
  // cameras look, HandCentre).
  SynthScene(HandModel hand, uint32_t seed, std::optional<HandModel> other_hand = std::nullopt,
             bool hand_in_scene = true);
  SynthScene(const SynthScene&) = delete;  // the skin texture refers to hand_
  SynthScene& operator=(const SynthScene&) = delete;

  const RayCaster& caster() const { return caster_; }
  const HandModel& hand() const { return hand_; }
  const std::optional<HandModel>& other_hand() const { return other_hand_; }
  const Lighting& lighting() const { return lighting_; }
  // The point cameras look at: the centre of the hand's joints' bounding box.
  Eigen::Vector3d HandCentre() const;

  // Linear RGB radiance along `ray` (unit direction) at `hit` (hit() must be true).
  // `sample_hash` picks the point on the key light's disc (soft shadows) and the ambient-occlusion
  // direction. With `shadows`, the hand and the sleeve cast key-light shadows (rays end at
  // kShadowRange) and darken the ambient light within kOcclusionRange of them.
  Eigen::Vector3f Shade(const Ray& ray, const RayHit& hit, uint32_t sample_hash,
                        bool shadows) const;

  static constexpr float kShadowRange = 0.6f;      // metres
  static constexpr float kOcclusionRange = 0.03f;  // metres

 private:
  Eigen::Vector3f ShadingNormal(const RayHit& hit) const;
  Eigen::Vector3f Albedo(SceneSurface surface, const Eigen::Vector3f& p, float* specular) const;
  bool KeyOccluded(const Eigen::Vector3f& p, const Eigen::Vector3f& n,
                   const Eigen::Vector2f& jitter) const;
  float AmbientVisibility(const Eigen::Vector3f& p, const Eigen::Vector3f& n,
                          const Eigen::Vector2f& jitter) const;

  HandModel hand_;
  uint32_t seed_;
  SkinTexture skin_;
  std::optional<HandModel> other_hand_;
  std::optional<SkinTexture> other_skin_;
  Newspaper newspaper_;
  Eigen::Vector3f sleeve_colour_;
  Lighting lighting_;
  std::vector<Eigen::Vector3f> vertices_, normals_;  // normals_: per vertex of the hands, else 0
  std::vector<Eigen::Vector3i> faces_;
  Eigen::AlignedBox3f occluder_box_;  // hand and sleeve: nothing else casts shadows
  Eigen::AlignedBox3f contact_box_;   // where ambient occlusion is traced
  RayCaster caster_;
};

}  // namespace handrig
