#include "handrig/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "handrig/core/error.h"

namespace handrig {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;

struct MeshBuilder {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  std::vector<uint32_t> ids;

  int Add(const Eigen::Vector3f& v) {
    vertices.push_back(v);
    return static_cast<int>(vertices.size()) - 1;
  }
  void Quad(int a, int b, int c, int d, SceneSurface id) {  // counter-clockwise a b c d
    faces.emplace_back(a, b, c);
    faces.emplace_back(a, c, d);
    ids.insert(ids.end(), 2, static_cast<uint32_t>(id));
  }
  // An axis-aligned box, faces outward (inward when `inside`).
  void Box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, SceneSurface id, bool inside) {
    int c[8];
    for (int i = 0; i < 8; ++i)
      c[i] = Add({i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()});
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
      if (inside)
        Quad(c[q[3]], c[q[2]], c[q[1]], c[q[0]], id);
      else
        Quad(c[q[0]], c[q[1]], c[q[2]], c[q[3]], id);
    }
  }
};

// An elliptic tube along -y over the forearm stub, open at the wrist end: the sleeve. It starts
// around the forearm and slopes down to rest on the table at its far end.
void AddSleeve(const HandModel& hand, MeshBuilder* mesh) {
  constexpr int kSegments = 48;
  const double s = hand.metres_per_hand_mm;
  const float half_width = static_cast<float>(37 * s), half_height = static_cast<float>(27 * s);
  const float x = static_cast<float>(hand.offset.x());
  const float near_z = std::max(static_cast<float>(hand.offset.z()), half_height);
  const float y0 = static_cast<float>(-40 * s), y1 = -0.62f;
  const int first = static_cast<int>(mesh->vertices.size());
  for (int i = 0; i < kSegments; ++i) {
    const float a = 2 * kPi * i / kSegments;
    const float dx = half_width * std::cos(a), dz = half_height * std::sin(a);
    mesh->Add({x + dx, y0, near_z + dz});
    mesh->Add({x + dx, y1, half_height + dz});
  }
  for (int i = 0; i < kSegments; ++i) {
    const int a = first + 2 * i, b = first + 2 * ((i + 1) % kSegments);
    mesh->Quad(a, b, b + 1, a + 1, SceneSurface::kSleeve);
  }
}

// Slab test: does origin + t * direction meet `box` for some t in [0, t_max]?
bool RayMeetsBox(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                 const Eigen::AlignedBox3f& box, float t_max) {
  float t0 = 0, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    const float inv = 1.0f / direction[a];
    float near = (box.min()[a] - origin[a]) * inv, far = (box.max()[a] - origin[a]) * inv;
    if (near > far) std::swap(near, far);
    t0 = std::max(t0, near);
    t1 = std::min(t1, far);
    if (t0 > t1) return false;
  }
  return true;
}

// A cosine-weighted direction about the unit normal n.
Eigen::Vector3f CosineDirection(const Eigen::Vector3f& n, const Eigen::Vector2f& jitter) {
  const Eigen::Vector3f u = n.unitOrthogonal(), v = n.cross(u);
  const float r = std::sqrt(jitter.x()), a = 2 * kPi * jitter.y();
  return (r * std::cos(a) * u + r * std::sin(a) * v + std::sqrt(std::max(0.0f, 1 - jitter.x())) * n)
      .normalized();
}

Lighting MakeLighting(uint32_t seed) {
  Lighting l;
  const float azimuth = 2 * kPi * HashToUnit(HashInts(seed, 81));
  const float elevation = (45 + 20 * HashToUnit(HashInts(seed, 82))) * kPi / 180;
  l.key_direction = {std::cos(elevation) * std::cos(azimuth),
                     std::cos(elevation) * std::sin(azimuth), std::sin(elevation)};
  l.key_colour = {1.0f, 0.95f, 0.87f};
  l.key_angular_radius = 4.0f * kPi / 180;
  const float fill_azimuth = azimuth + kPi * (0.8f + 0.4f * HashToUnit(HashInts(seed, 83)));
  l.fill_direction =
      Eigen::Vector3f(std::cos(fill_azimuth), std::sin(fill_azimuth), 0.8f).normalized();
  l.fill_colour = {0.22f, 0.24f, 0.28f};
  l.sky_colour = {0.36f, 0.38f, 0.42f};
  l.ground_colour = {0.16f, 0.14f, 0.12f};
  return l;
}

}  // namespace

SynthScene::SynthScene(HandModel hand, uint32_t seed, std::optional<HandModel> other_hand,
                       bool hand_in_scene)
    : hand_(std::move(hand)),
      seed_(seed),
      skin_(hand_, seed),
      other_hand_(std::move(other_hand)),
      caster_({}, {}) {
  MeshBuilder mesh;
  if (hand_in_scene) {
    mesh.vertices = hand_.mesh.vertices;
    mesh.faces = hand_.mesh.faces;
    mesh.ids.assign(hand_.mesh.faces.size(), static_cast<uint32_t>(SceneSurface::kHand));
  }
  size_t other_first_vertex = 0;
  if (other_hand_) {
    other_skin_.emplace(*other_hand_, seed);
    other_first_vertex = mesh.vertices.size();
    const int shift = static_cast<int>(other_first_vertex);
    for (const Eigen::Vector3f& v : other_hand_->mesh.vertices) mesh.Add(v);
    for (const Eigen::Vector3i& f : other_hand_->mesh.faces)
      mesh.faces.push_back(f + Eigen::Vector3i::Constant(shift));
    mesh.ids.resize(mesh.faces.size(), static_cast<uint32_t>(SceneSurface::kOtherHand));
    AddSleeve(*other_hand_, &mesh);
  }
  mesh.Box({-0.7f, -0.45f, -0.03f}, {0.7f, 0.55f, 0.0f}, SceneSurface::kTable, false);
  if (hand_in_scene) AddSleeve(hand_, &mesh);
  mesh.Box({-2.2f, -2.0f, -0.75f}, {2.2f, 2.6f, 1.7f}, SceneSurface::kRoom, true);
  vertices_ = mesh.vertices;
  faces_ = mesh.faces;
  normals_.assign(vertices_.size(), Eigen::Vector3f::Zero());
  if (hand_in_scene)
    std::copy(hand_.mesh.normals.begin(), hand_.mesh.normals.end(), normals_.begin());
  if (other_hand_)
    std::copy(other_hand_->mesh.normals.begin(), other_hand_->mesh.normals.end(),
              normals_.begin() + static_cast<long>(other_first_vertex));
  caster_ = RayCaster(mesh.vertices, mesh.faces, mesh.ids);
  for (size_t f = 0; f < faces_.size(); ++f) {
    const auto id = static_cast<SceneSurface>(mesh.ids[f]);
    if (id != SceneSurface::kHand && id != SceneSurface::kSleeve && id != SceneSurface::kOtherHand)
      continue;
    for (int c = 0; c < 3; ++c) occluder_box_.extend(vertices_[faces_[f][c]]);
  }
  for (const Eigen::Vector3f& v : hand_.mesh.vertices) contact_box_.extend(v);
  contact_box_.min() -= Eigen::Vector3f::Constant(kOcclusionRange);
  contact_box_.max() += Eigen::Vector3f::Constant(kOcclusionRange);

  const Eigen::Vector3d centre = HandCentre();
  newspaper_.seed = HashInts(seed, 91);
  newspaper_.angle = (HashToUnit(HashInts(seed, 92)) - 0.5f) * 0.5f;
  newspaper_.centre = {
      static_cast<float>(centre.x()) + 0.06f * (HashToUnit(HashInts(seed, 93)) - 0.5f),
      static_cast<float>(centre.y()) + 0.02f};
  const Eigen::Vector3f fabrics[] = {
      SrgbToLinear({0.16f, 0.2f, 0.34f}), SrgbToLinear({0.35f, 0.35f, 0.37f}),
      SrgbToLinear({0.42f, 0.14f, 0.16f}), SrgbToLinear({0.2f, 0.32f, 0.24f})};
  sleeve_colour_ = fabrics[HashInts(seed, 94) % 4];
  lighting_ = MakeLighting(seed);
}

Eigen::Vector3d SynthScene::HandCentre() const {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& j : hand_.joints) box.extend(j);
  return box.center();
}

Eigen::Vector3f SynthScene::ShadingNormal(const RayHit& hit) const {
  if (hit.geometry_id != static_cast<uint32_t>(SceneSurface::kHand) &&
      hit.geometry_id != static_cast<uint32_t>(SceneSurface::kOtherHand))
    return hit.normal;
  const Eigen::Vector3i& f = faces_[hit.triangle];
  const Eigen::Vector3f n = (1 - hit.barycentric.sum()) * normals_[f[0]] +
                            hit.barycentric.x() * normals_[f[1]] +
                            hit.barycentric.y() * normals_[f[2]];
  return n.normalized();
}

Eigen::Vector3f SynthScene::Albedo(SceneSurface surface, const Eigen::Vector3f& p,
                                   float* specular) const {
  *specular = 0.02f;
  switch (surface) {
    case SceneSurface::kHand: {
      const SkinMaterial skin = skin_.At(p);
      *specular = skin.specular;
      return skin.albedo;
    }
    case SceneSurface::kOtherHand: {
      const SkinMaterial skin = other_skin_->At(p);
      *specular = skin.specular;
      return skin.albedo;
    }
    case SceneSurface::kTable:
      if (p.z() > -1e-4f && newspaper_.Covers(p)) return newspaper_.Albedo(p);
      return WoodAlbedo(p, seed_);
    case SceneSurface::kSleeve:
      *specular = 0;
      return FabricAlbedo(p, sleeve_colour_, seed_);
    case SceneSurface::kRoom:
      *specular = 0;
      if (p.z() < -0.749f) return FloorAlbedo(p, seed_);
      if (p.z() > 1.699f) return Eigen::Vector3f::Constant(0.8f);
      return WallAlbedo(p, seed_);
  }
  HR_CHECK(false, "unknown scene surface");
}

bool SynthScene::KeyOccluded(const Eigen::Vector3f& p, const Eigen::Vector3f& n,
                             const Eigen::Vector2f& jitter) const {
  // A direction on the light's disc: concentric-ish polar sample.
  const Eigen::Vector3f& d = lighting_.key_direction;
  const Eigen::Vector3f u = d.unitOrthogonal(), v = d.cross(u);
  const float r = lighting_.key_angular_radius * std::sqrt(jitter.x());
  const float a = 2 * kPi * jitter.y();
  Ray shadow;
  shadow.origin = p + 2e-4f * n;
  shadow.direction = (d + r * std::cos(a) * u + r * std::sin(a) * v).normalized();
  shadow.t_near = 1e-4f;
  shadow.t_far = kShadowRange;
  if (!RayMeetsBox(shadow.origin, shadow.direction, occluder_box_, kShadowRange)) return false;
  return caster_.Occluded(shadow);
}

float SynthScene::AmbientVisibility(const Eigen::Vector3f& p, const Eigen::Vector3f& n,
                                    const Eigen::Vector2f& jitter) const {
  if (!contact_box_.contains(p)) return 1;
  Ray probe;
  probe.origin = p + 2e-4f * n;
  probe.direction = CosineDirection(n, jitter);
  probe.t_near = 1e-4f;
  probe.t_far = kOcclusionRange;
  return caster_.Occluded(probe) ? 0.3f : 1.0f;
}

Eigen::Vector3f SynthScene::Shade(const Ray& ray, const RayHit& hit, uint32_t sample_hash,
                                  bool shadows) const {
  const Eigen::Vector2f jitter(HashToUnit(HashInts(sample_hash, 1)),
                               HashToUnit(HashInts(sample_hash, 2)));
  const auto surface = static_cast<SceneSurface>(hit.geometry_id);
  const Eigen::Vector3f p = ray.origin + hit.distance * ray.direction;
  Eigen::Vector3f n = ShadingNormal(hit);
  if (n.dot(ray.direction) > 0) n = -n;  // seen from behind (the inside of the sleeve)
  float specular = 0;
  const Eigen::Vector3f albedo = Albedo(surface, p, &specular);
  const Lighting& l = lighting_;
  // Hemisphere light, a fill light and the key light; skin gets a slightly wrapped diffuse term
  // (a cheap stand-in for subsurface scattering).
  const float up = 0.5f + 0.5f * n.z();
  Eigen::Vector3f irradiance = l.ground_colour + up * (l.sky_colour - l.ground_colour);
  irradiance += std::max(0.0f, n.dot(l.fill_direction)) * l.fill_colour;
  if (shadows && surface != SceneSurface::kRoom) {
    const Eigen::Vector2f ao_jitter(HashToUnit(HashInts(sample_hash, 3)),
                                    HashToUnit(HashInts(sample_hash, 4)));
    irradiance *= AmbientVisibility(p, n, ao_jitter);
  }
  const bool skin = surface == SceneSurface::kHand || surface == SceneSurface::kOtherHand;
  const float wrap = skin ? 0.25f : 0.0f;
  const float key_cos = (n.dot(l.key_direction) + wrap) / (1 + wrap);
  float key = 0;
  if (key_cos > 0) {
    const bool lit = !shadows || surface == SceneSurface::kRoom || !KeyOccluded(p, n, jitter);
    key = lit ? key_cos : 0;
  }
  Eigen::Vector3f colour = albedo.cwiseProduct(irradiance + key * l.key_colour);
  if (key > 0 && specular > 0) {
    const Eigen::Vector3f half = (l.key_direction - ray.direction).normalized();
    colour += specular * std::pow(std::max(0.0f, n.dot(half)), 24.0f) * l.key_colour;
  }
  return colour;
}

}  // namespace handrig
