#include "sim/renderer.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "common/error.h"
#include "common/options.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Side of the square pixel tiles traced as one 16-ray packet.
constexpr int kTile = 4;
constexpr float kAmbient = 0.35f;
constexpr float kDiffuse = 0.65f;

std::string EmbreeErrorName(RTCError error) {
  switch (error) {
    case RTC_ERROR_NONE:
      return "none";
    case RTC_ERROR_UNKNOWN:
      return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
  }
  return "error " + std::to_string(static_cast<int>(error));
}

void ThrowOnEmbreeError(RTCDevice device, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE) throw Error(std::string("Embree: ") + what + ": " + EmbreeErrorName(error));
}

// What a pixel's primary ray produced before noise.
struct PixelHit {
  float depth = 0.0f;
  Rgb color = Rgb::Zero();
  int32_t instance = -1;
  // |cos| of the angle between the ray and the surface normal.
  float cos_incidence = 0.0f;
};

}  // namespace

struct EmbreeRenderer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  // Per Embree geometry id: the Scene instance index, its mesh and the mesh-from-world transform.
  std::vector<int32_t> instance_of_geometry;
  std::vector<std::shared_ptr<const TriangleMesh>> meshes;
  std::vector<Eigen::Matrix3f> mesh_from_world_rotation;
  std::vector<Eigen::Vector3f> mesh_from_world_translation;

  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }

  // Colour, instance and incidence of the hit of geometry `geom_id`, triangle `prim_id` at world `point`.
  PixelHit Shade(unsigned geom_id, unsigned prim_id, float u, float v, const Eigen::Vector3f& point,
                 const Eigen::Vector3f& ng, const Eigen::Vector3f& dir) const {
    PixelHit hit;
    hit.instance = instance_of_geometry[geom_id];
    const Eigen::Vector3f mesh_point = mesh_from_world_rotation[geom_id] * point + mesh_from_world_translation[geom_id];
    const Rgb albedo = meshes[geom_id]->ColorAt(static_cast<int>(prim_id), u, v, mesh_point);
    const float norms = ng.norm() * dir.norm();
    hit.cos_incidence = norms > 0.0f ? std::min(1.0f, std::abs(ng.dot(dir)) / norms) : 0.0f;
    const float shade = kAmbient + kDiffuse * hit.cos_incidence;
    hit.color = (albedo.cast<float>() * shade).array().min(254.5f).matrix().unaryExpr([](float c) {
      return static_cast<uint8_t>(c + 0.5f);
    });
    return hit;
  }
};

EmbreeRenderer::EmbreeRenderer(const Scene& scene, bool include_ceiling) : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice(nullptr);
  if (impl_->device == nullptr)
    throw Error("Embree: cannot create a device: " + EmbreeErrorName(rtcGetDeviceError(nullptr)));
  impl_->scene = rtcNewScene(impl_->device);
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    const SceneInstance& instance = scene.instances[i];
    if (instance.is_ceiling && !include_ceiling) continue;
    if (instance.mesh == nullptr)
      throw InputError("EmbreeRenderer: scene instance " + std::to_string(i) + " has no mesh");
    const TriangleMesh& mesh = *instance.mesh;
    mesh.Check();
    if (mesh.triangles.empty()) continue;
    RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), mesh.vertices.size()));
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(unsigned), mesh.triangles.size()));
    if (vertices == nullptr || indices == nullptr) {
      rtcReleaseGeometry(geometry);
      ThrowOnEmbreeError(impl_->device, "cannot allocate geometry buffers");
      throw Error("Embree: cannot allocate geometry buffers");
    }
    const Rigid3d world_from_mesh = instance.world_from_mesh.ToRigid();
    const Eigen::Matrix3d rotation = world_from_mesh.rotation.toRotationMatrix();
    for (size_t k = 0; k < mesh.vertices.size(); ++k) {
      const Eigen::Vector3d p = rotation * mesh.vertices[k].cast<double>() + world_from_mesh.translation;
      for (int j = 0; j < 3; ++j) vertices[3 * k + j] = static_cast<float>(p[j]);
    }
    for (size_t k = 0; k < mesh.triangles.size(); ++k) {
      for (int j = 0; j < 3; ++j) indices[3 * k + j] = static_cast<unsigned>(mesh.triangles[k][j]);
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(impl_->scene, geometry, static_cast<unsigned>(impl_->meshes.size()));
    rtcReleaseGeometry(geometry);
    impl_->instance_of_geometry.push_back(static_cast<int32_t>(i));
    impl_->meshes.push_back(instance.mesh);
    const Rigid3d mesh_from_world = world_from_mesh.Inverse();
    impl_->mesh_from_world_rotation.push_back(mesh_from_world.rotation.toRotationMatrix().cast<float>());
    impl_->mesh_from_world_translation.push_back(mesh_from_world.translation.cast<float>());
  }
  rtcCommitScene(impl_->scene);
  ThrowOnEmbreeError(impl_->device, "cannot build the scene");
}

EmbreeRenderer::~EmbreeRenderer() = default;

RgbdFrame EmbreeRenderer::Render(const PinholeCamera& camera, const Rigid3d& world_from_camera,
                                 const SensorOptions& sensor, uint64_t frame_index) const {
  camera.Check();
  sensor.Check();
  const int width = camera.width, height = camera.height;
  RgbdFrame frame;
  frame.width = width;
  frame.height = height;
  frame.depth.assign(static_cast<size_t>(width) * height, 0.0f);
  frame.color.assign(static_cast<size_t>(width) * height, Rgb::Zero());
  frame.instance.assign(static_cast<size_t>(width) * height, -1);

  const Eigen::Matrix3f rotation = world_from_camera.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f origin = world_from_camera.translation.cast<float>();
  std::vector<float> cos_incidence(sensor.enabled ? frame.depth.size() : 0, 0.0f);
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  // Camera-frame ray slopes of pixel centres, so rays have unit camera z and the hit distance is the depth.
  std::vector<float> slope_x(width), slope_y(height);
  for (int u = 0; u < width; ++u) slope_x[u] = static_cast<float>((u - camera.cx) / camera.fx);
  for (int v = 0; v < height; ++v) slope_y[v] = static_cast<float>((v - camera.cy) / camera.fy);
  const Eigen::Vector3f axis_x = rotation.col(0), axis_y = rotation.col(1), axis_z = rotation.col(2);

  tbb::parallel_for(tbb::blocked_range<int>(0, tiles_y), [&](const tbb::blocked_range<int>& rows) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    RTCRayHit16 packet;
    alignas(64) int valid[16];  // Embree reads the mask with aligned 64-byte loads
    for (int ty = rows.begin(); ty != rows.end(); ++ty) {
      for (int tx = 0; tx < tiles_x; ++tx) {
        for (int k = 0; k < 16; ++k) {
          const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
          const bool inside = u < width && v < height;
          valid[k] = inside ? -1 : 0;
          const Eigen::Vector3f dir =
              inside ? Eigen::Vector3f(axis_x * slope_x[u] + axis_y * slope_y[v] + axis_z) : axis_z;
          packet.ray.org_x[k] = origin.x();
          packet.ray.org_y[k] = origin.y();
          packet.ray.org_z[k] = origin.z();
          packet.ray.tnear[k] = 0.0f;
          packet.ray.dir_x[k] = dir.x();
          packet.ray.dir_y[k] = dir.y();
          packet.ray.dir_z[k] = dir.z();
          packet.ray.time[k] = 0.0f;
          packet.ray.tfar[k] = std::numeric_limits<float>::infinity();
          packet.ray.mask[k] = 0xFFFFFFFFu;
          packet.ray.id[k] = static_cast<unsigned>(k);
          packet.ray.flags[k] = 0;
          packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
          packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, impl_->scene, &context, &packet);
        for (int k = 0; k < 16; ++k) {
          if (!valid[k] || packet.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
          const int u = tx * kTile + k % kTile, v = ty * kTile + k / kTile;
          const size_t index = static_cast<size_t>(v) * width + u;
          const float t = packet.ray.tfar[k];
          const Eigen::Vector3f dir(packet.ray.dir_x[k], packet.ray.dir_y[k], packet.ray.dir_z[k]);
          const Eigen::Vector3f ng(packet.hit.Ng_x[k], packet.hit.Ng_y[k], packet.hit.Ng_z[k]);
          const PixelHit hit = impl_->Shade(packet.hit.geomID[k], packet.hit.primID[k], packet.hit.u[k],
                                            packet.hit.v[k], origin + t * dir, ng, dir);
          frame.color[index] = hit.color;
          frame.instance[index] = hit.instance;
          frame.depth[index] = t;
          if (sensor.enabled) cos_incidence[index] = hit.cos_incidence;
        }
      }
    }
  });
  ApplySensor(sensor, frame_index, cos_incidence, &frame);
  return frame;
}

bool EmbreeRenderer::CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t, double* t,
                             int32_t* instance, Eigen::Vector3d* normal) const {
  SMNET_CHECK_MSG(origin.allFinite() && direction.allFinite() && direction.squaredNorm() > 0.0,
                  "CastRay needs a finite origin and a finite non-zero direction");
  SMNET_CHECK_MSG(max_t > 0.0, "CastRay needs max_t > 0");
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rayhit;
  rayhit.ray.org_x = static_cast<float>(origin.x());
  rayhit.ray.org_y = static_cast<float>(origin.y());
  rayhit.ray.org_z = static_cast<float>(origin.z());
  rayhit.ray.tnear = 0.0f;
  rayhit.ray.dir_x = static_cast<float>(direction.x());
  rayhit.ray.dir_y = static_cast<float>(direction.y());
  rayhit.ray.dir_z = static_cast<float>(direction.z());
  rayhit.ray.time = 0.0f;
  rayhit.ray.tfar = static_cast<float>(std::min(max_t, static_cast<double>(std::numeric_limits<float>::max())));
  rayhit.ray.mask = 0xFFFFFFFFu;
  rayhit.ray.id = 0;
  rayhit.ray.flags = 0;
  rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rayhit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rayhit);
  if (rayhit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  if (t != nullptr) *t = rayhit.ray.tfar;
  if (instance != nullptr) *instance = impl_->instance_of_geometry[rayhit.hit.geomID];
  if (normal != nullptr) *normal = Eigen::Vector3d(rayhit.hit.Ng_x, rayhit.hit.Ng_y, rayhit.hit.Ng_z).normalized();
  return true;
}

bool EmbreeRenderer::Occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t) const {
  SMNET_CHECK_MSG(origin.allFinite() && direction.allFinite() && direction.squaredNorm() > 0.0,
                  "Occluded needs a finite origin and a finite non-zero direction");
  SMNET_CHECK_MSG(max_t > 0.0, "Occluded needs max_t > 0");
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  ray.org_x = static_cast<float>(origin.x());
  ray.org_y = static_cast<float>(origin.y());
  ray.org_z = static_cast<float>(origin.z());
  ray.tnear = 0.0f;
  ray.dir_x = static_cast<float>(direction.x());
  ray.dir_y = static_cast<float>(direction.y());
  ray.dir_z = static_cast<float>(direction.z());
  ray.time = 0.0f;
  ray.tfar = static_cast<float>(std::min(max_t, static_cast<double>(std::numeric_limits<float>::max())));
  ray.mask = 0xFFFFFFFFu;
  ray.id = 0;
  ray.flags = 0;
  rtcOccluded1(impl_->scene, &context, &ray);
  // Embree sets tfar to -inf when the ray is occluded.
  return ray.tfar < 0.0f;
}

PointCloud UnprojectFrame(const RgbdFrame& frame, const PinholeCamera& camera, const Rigid3d& world_from_camera,
                          double max_height_above_camera, std::vector<int32_t>* instances) {
  const size_t num_pixels = static_cast<size_t>(frame.width) * frame.height;
  if (frame.width != camera.width || frame.height != camera.height) {
    std::ostringstream message;
    message << "UnprojectFrame: frame of " << frame.width << "x" << frame.height << " for a camera of " << camera.width
            << "x" << camera.height;
    throw InputError(message.str());
  }
  if (frame.depth.size() != num_pixels || frame.color.size() != num_pixels ||
      (instances != nullptr && frame.instance.size() != num_pixels)) {
    throw InputError("UnprojectFrame: the frame's depth, colour or instance array does not match its size");
  }
  const Eigen::Matrix3f rotation = world_from_camera.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f translation = world_from_camera.translation.cast<float>();
  const float max_z = static_cast<float>(world_from_camera.translation.z() + max_height_above_camera);
  PointCloud cloud;
  if (instances != nullptr) instances->clear();
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      const size_t index = static_cast<size_t>(v) * frame.width + u;
      const float depth = frame.depth[index];
      if (!(depth > 0.0f)) continue;
      const Eigen::Vector3f p_camera(static_cast<float>((u - camera.cx) / camera.fx) * depth,
                                     static_cast<float>((v - camera.cy) / camera.fy) * depth, depth);
      const Eigen::Vector3f p_world = rotation * p_camera + translation;
      if (p_world.z() > max_z) continue;
      cloud.positions.push_back(p_world);
      cloud.colors.push_back(frame.color[index]);
      if (instances != nullptr) instances->push_back(frame.instance[index]);
    }
  }
  return cloud;
}

Rigid3d AgentCameraPose(double x, double y, double heading, double floor_z, double camera_height,
                        double tilt_down_degrees) {
  const double tilt = tilt_down_degrees * kPi / 180.0;
  // Camera axes in the world: z forward along the heading pitched down, x right, y = z cross x (down).
  const Eigen::Vector3d forward(std::cos(heading) * std::cos(tilt), std::sin(heading) * std::cos(tilt),
                                -std::sin(tilt));
  const Eigen::Vector3d right(std::sin(heading), -std::cos(heading), 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d rotation;
  rotation.col(0) = right;
  rotation.col(1) = down;
  rotation.col(2) = forward;
  return Rigid3d(Eigen::Quaterniond(rotation), Eigen::Vector3d(x, y, floor_z + camera_height));
}

}  // namespace smnet::sim
