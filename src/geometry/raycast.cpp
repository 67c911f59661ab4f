#include "handrig/geometry/raycast.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <string>

#include "handrig/core/error.h"

namespace handrig {

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;
  std::vector<uint32_t> geometry_ids;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  void ThrowOnDeviceError(const char* what) const {
    const RTCError code = rtcGetDeviceError(device);
    if (code != RTC_ERROR_NONE)
      throw Error(std::string("embree failed: ") + what,
                  "embree error code " + std::to_string(code),
                  "the mesh may be too large for the available memory");
  }

  RayHit MakeHit(float t, uint32_t prim, float u, float v) const {
    RayHit hit;
    hit.distance = t;
    hit.triangle = prim;
    hit.geometry_id = geometry_ids.empty() ? 0 : geometry_ids[prim];
    hit.barycentric = {u, v};
    const Eigen::Vector3i& f = faces[prim];
    const Eigen::Vector3f n =
        (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]);
    hit.normal = n.normalized();
    return hit;
  }
};

namespace {

RTCRayHit ToEmbree(const Ray& ray) {
  RTCRayHit rh;
  rh.ray.org_x = ray.origin.x();
  rh.ray.org_y = ray.origin.y();
  rh.ray.org_z = ray.origin.z();
  rh.ray.dir_x = ray.direction.x();
  rh.ray.dir_y = ray.direction.y();
  rh.ray.dir_z = ray.direction.z();
  rh.ray.tnear = ray.t_near;
  rh.ray.tfar = ray.t_far;
  rh.ray.time = 0;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

}  // namespace

RayCaster::RayCaster(const std::vector<Eigen::Vector3f>& vertices,
                     const std::vector<Eigen::Vector3i>& faces,
                     const std::vector<uint32_t>& geometry_ids)
    : impl_(std::make_unique<Impl>()) {
  HR_CHECK(geometry_ids.empty() || geometry_ids.size() == faces.size(),
           "RayCaster: one geometry id per face");
  for (const Eigen::Vector3i& f : faces)
    HR_CHECK(f.minCoeff() >= 0 && f.maxCoeff() < static_cast<int>(vertices.size()),
             "RayCaster: face index out of range");
  impl_->vertices = vertices;
  impl_->faces = faces;
  impl_->geometry_ids = geometry_ids;
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw Error("embree failed: cannot create a device");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  if (!faces.empty()) {
    RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                           RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                           vertices.size()));
    auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), faces.size()));
    impl_->ThrowOnDeviceError("allocating buffers");
    for (size_t i = 0; i < vertices.size(); ++i)
      for (int c = 0; c < 3; ++c) vb[3 * i + c] = vertices[i][c];
    for (size_t i = 0; i < faces.size(); ++i)
      for (int c = 0; c < 3; ++c) ib[3 * i + c] = static_cast<unsigned>(faces[i][c]);
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(impl_->scene, geometry);
    rtcReleaseGeometry(geometry);
  }
  rtcCommitScene(impl_->scene);
  impl_->ThrowOnDeviceError("building the scene");
}

RayCaster::~RayCaster() = default;
RayCaster::RayCaster(RayCaster&&) noexcept = default;
RayCaster& RayCaster::operator=(RayCaster&&) noexcept = default;

size_t RayCaster::num_triangles() const { return impl_->faces.size(); }

RayHit RayCaster::Intersect(const Ray& ray) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh = ToEmbree(ray);
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return {};
  return impl_->MakeHit(rh.ray.tfar, rh.hit.primID, rh.hit.u, rh.hit.v);
}

void RayCaster::IntersectBatch(std::span<const Ray> rays, std::span<RayHit> hits) const {
  HR_CHECK(rays.size() == hits.size(), "IntersectBatch: one hit per ray");
  constexpr size_t kLanes = 16;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (size_t begin = 0; begin < rays.size(); begin += kLanes) {
    const size_t n = std::min(kLanes, rays.size() - begin);
    alignas(64) int valid[kLanes];
    RTCRayHit16 packet;
    for (size_t lane = 0; lane < kLanes; ++lane) {
      valid[lane] = lane < n ? -1 : 0;
      const RTCRayHit one = ToEmbree(lane < n ? rays[begin + lane] : Ray{});
      packet.ray.org_x[lane] = one.ray.org_x;
      packet.ray.org_y[lane] = one.ray.org_y;
      packet.ray.org_z[lane] = one.ray.org_z;
      packet.ray.dir_x[lane] = one.ray.dir_x;
      packet.ray.dir_y[lane] = one.ray.dir_y;
      packet.ray.dir_z[lane] = one.ray.dir_z;
      packet.ray.tnear[lane] = one.ray.tnear;
      packet.ray.tfar[lane] = one.ray.tfar;
      packet.ray.time[lane] = 0;
      packet.ray.mask[lane] = 0xFFFFFFFFu;
      packet.ray.id[lane] = 0;
      packet.ray.flags[lane] = 0;
      packet.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
      packet.hit.primID[lane] = RTC_INVALID_GEOMETRY_ID;
      packet.hit.instID[0][lane] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, impl_->scene, &context, &packet);
    for (size_t lane = 0; lane < n; ++lane) {
      hits[begin + lane] = packet.hit.geomID[lane] == RTC_INVALID_GEOMETRY_ID
                               ? RayHit{}
                               : impl_->MakeHit(packet.ray.tfar[lane], packet.hit.primID[lane],
                                                packet.hit.u[lane], packet.hit.v[lane]);
    }
  }
}

bool RayCaster::Occluded(const Ray& ray) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay r = ToEmbree(ray).ray;
  rtcOccluded1(impl_->scene, &context, &r);
  return r.tfar < 0;  // embree sets tfar to -inf when occluded
}

}  // namespace handrig
