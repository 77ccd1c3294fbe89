#include "proto/topics.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

#include "common/error.h"

namespace smnet::proto {
namespace {

static_assert(static_cast<int>(TourState::kReceiving) == smnet_proto_TOUR_RECEIVING &&
                  static_cast<int>(TourState::kBusy) == smnet_proto_TOUR_BUSY,
              "TourState must list the IDL enumerators in order");
static_assert(static_cast<int>(ObjectState::kUnchanged) == smnet_proto_OBJECT_UNCHANGED &&
                  static_cast<int>(ObjectState::kMoved) == smnet_proto_OBJECT_MOVED &&
                  static_cast<int>(ObjectState::kAdded) == smnet_proto_OBJECT_ADDED &&
                  static_cast<int>(ObjectState::kRemoved) == smnet_proto_OBJECT_REMOVED &&
                  static_cast<int>(ObjectState::kUnobserved) == smnet_proto_OBJECT_UNOBSERVED &&
                  kNumObjectStates == smnet_proto_OBJECT_UNOBSERVED + 1,
              "ObjectState (common/object_state.h) must list the IDL enumerators in order");
static_assert(static_cast<int>(QueryKind::kLabel) == smnet_proto_QUERY_LABEL &&
                  static_cast<int>(QueryKind::kChangesSince) == smnet_proto_QUERY_CHANGES_SINCE,
              "QueryKind must list the IDL enumerators in order");
static_assert(sizeof(smnet_proto_TourChunk::environment) == kBoundedChars + 1,
              "kBoundedChars must match the string<64> of proto/smnet.idl");

dds_duration_t Seconds(double s) { return static_cast<dds_duration_t>(s * 1e9); }

// Copies `value` into the bounded C string `out` of kBoundedChars + 1 characters; `field` names it.
void CopyBounded(const std::string& value, const std::string& field, char* out) {
  if (value.size() > kBoundedChars) {
    throw InputError(field + " is " + std::to_string(value.size()) + " characters long: the protocol allows at most " +
                     std::to_string(kBoundedChars));
  }
  std::memcpy(out, value.c_str(), value.size() + 1);
}

std::string FromBounded(const char* value) { return std::string(value, strnlen(value, kBoundedChars + 1)); }

// An unbounded C string pointing at `value`, which Cyclone only reads.
char* PointAt(const std::string& value) { return const_cast<char*>(value.c_str()); }

std::string FromUnbounded(const char* value) { return value ? std::string(value) : std::string(); }

uint32_t SequenceLength(size_t size, const std::string& field) {
  if (size > std::numeric_limits<uint32_t>::max()) {
    throw InputError(field + " has " + std::to_string(size) + " elements: a DDS sequence holds at most 2^32 - 1");
  }
  return static_cast<uint32_t>(size);
}

// Points the sequence `out` at `size` elements at `data`, which stay owned by the caller.
template <typename Sequence, typename T>
void PointSequence(T* data, size_t size, const std::string& field, Sequence* out) {
  out->_length = out->_maximum = SequenceLength(size, field);
  out->_buffer = size == 0 ? nullptr : data;
  out->_release = false;
}

template <typename T, typename Sequence>
std::vector<T> FromSequence(const Sequence& in) {
  return in._length == 0 ? std::vector<T>() : std::vector<T>(in._buffer, in._buffer + in._length);
}

void ToC(const Box3& in, smnet_proto_Box* out) {
  for (int i = 0; i < 3; ++i) {
    out->center[i] = in.center[i];
    out->size[i] = in.size[i];
  }
  out->yaw = in.yaw;
}

Box3 FromC(const smnet_proto_Box& in) {
  Box3 box;
  box.center = Eigen::Vector3d(in.center[0], in.center[1], in.center[2]);
  box.size = Eigen::Vector3d(in.size[0], in.size[1], in.size[2]);
  box.yaw = in.yaw;
  return box;
}

void ToC(const ObjectChange& in, const std::string& field, smnet_proto_ObjectChange* out) {
  out->uid = in.uid;
  CopyBounded(in.label, field + ".label", out->label);
  out->state = static_cast<smnet_proto_ObjectState>(in.state);
  out->has_before = in.has_before;
  ToC(in.before, &out->before);
  out->has_after = in.has_after;
  ToC(in.after, &out->after);
  for (int i = 0; i < 3; ++i) out->displacement[i] = in.displacement[i];
  out->confidence = in.confidence;
}

ObjectChange FromC(const smnet_proto_ObjectChange& in) {
  ObjectChange out;
  out.uid = in.uid;
  out.label = FromBounded(in.label);
  out.state = static_cast<ObjectState>(in.state);
  out.has_before = in.has_before;
  out.before = FromC(in.before);
  out.has_after = in.has_after;
  out.after = FromC(in.after);
  out.displacement = Eigen::Vector3d(in.displacement[0], in.displacement[1], in.displacement[2]);
  out.confidence = in.confidence;
  return out;
}

void ToC(const ObjectLocation& in, const std::string& field, smnet_proto_ObjectLocation* out) {
  out->uid = in.uid;
  CopyBounded(in.label, field + ".label", out->label);
  out->state = static_cast<smnet_proto_ObjectState>(in.state);
  out->present = in.present;
  ToC(in.now, &out->now);
  CopyBounded(in.now_tour, field + ".now_tour", out->now_tour);
  out->has_was = in.has_was;
  ToC(in.was, &out->was);
  CopyBounded(in.was_tour, field + ".was_tour", out->was_tour);
  CopyBounded(in.changed_tour, field + ".changed_tour", out->changed_tour);
  out->changed_ns = in.changed_ns;
}

ObjectLocation FromC(const smnet_proto_ObjectLocation& in) {
  ObjectLocation out;
  out.uid = in.uid;
  out.label = FromBounded(in.label);
  out.state = static_cast<ObjectState>(in.state);
  out.present = in.present;
  out.now = FromC(in.now);
  out.now_tour = FromBounded(in.now_tour);
  out.has_was = in.has_was;
  out.was = FromC(in.was);
  out.was_tour = FromBounded(in.was_tour);
  out.changed_tour = FromBounded(in.changed_tour);
  out.changed_ns = in.changed_ns;
  return out;
}

std::string Element(const char* field, size_t i) { return std::string(field) + "[" + std::to_string(i) + "]"; }

}  // namespace

QosPtr MakeQos(QosProfile profile, double max_blocking_s) {
  QosPtr qos(dds_create_qos());
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, Seconds(max_blocking_s));
  if (profile == QosProfile::kStream) {
    dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
    dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
    return qos;
  }
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(qos.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_durability_service(qos.get(), 0, DDS_HISTORY_KEEP_LAST, 1, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED,
                              DDS_LENGTH_UNLIMITED);
  if (profile == QosProfile::kLatestWithLease) {
    dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, Seconds(kHealthLeaseS));
  }
  return qos;
}

void ToC(const TourChunk& in, smnet_proto_TourChunk* out, WriteScratch*) {
  CopyBounded(in.environment, "TourChunk.environment", out->environment);
  CopyBounded(in.tour, "TourChunk.tour", out->tour);
  out->index = in.index;
  out->crc32 = in.crc32;
  out->upload = in.upload;
  out->replace = in.replace;
  PointSequence(const_cast<uint8_t*>(in.payload.data()), in.payload.size(), "TourChunk.payload", &out->payload);
}

TourChunk FromC(const smnet_proto_TourChunk& in) {
  TourChunk out;
  out.environment = FromBounded(in.environment);
  out.tour = FromBounded(in.tour);
  out.index = in.index;
  out.crc32 = in.crc32;
  out.upload = in.upload;
  out.replace = in.replace;
  out.payload = FromSequence<uint8_t>(in.payload);
  return out;
}

void ToC(const TourCommit& in, smnet_proto_TourCommit* out, WriteScratch* scratch) {
  CopyBounded(in.environment, "TourCommit.environment", out->environment);
  CopyBounded(in.tour, "TourCommit.tour", out->tour);
  out->chunk_count = in.chunk_count;
  out->point_count = in.point_count;
  out->checksum = in.checksum;
  out->upload = in.upload;
  out->replace = in.replace;
  const PinholeCamera& camera = in.views.camera;
  out->camera = smnet_proto_Camera{static_cast<uint32_t>(std::max(0, camera.width)),
                                   static_cast<uint32_t>(std::max(0, camera.height)), camera.fx, camera.fy, camera.cx,
                                   camera.cy};
  scratch->poses.assign(in.views.world_from_camera.size(), smnet_proto_CameraPose{});
  for (size_t i = 0; i < in.views.world_from_camera.size(); ++i) {
    const Rigid3d& pose = in.views.world_from_camera[i];
    smnet_proto_CameraPose& c = scratch->poses[i];
    for (int k = 0; k < 3; ++k) c.translation[k] = pose.translation[k];
    c.rotation[0] = pose.rotation.w();
    c.rotation[1] = pose.rotation.x();
    c.rotation[2] = pose.rotation.y();
    c.rotation[3] = pose.rotation.z();
  }
  PointSequence(scratch->poses.data(), scratch->poses.size(), "TourCommit.views", &out->views);
}

TourCommit FromC(const smnet_proto_TourCommit& in) {
  TourCommit out;
  out.environment = FromBounded(in.environment);
  out.tour = FromBounded(in.tour);
  out.chunk_count = in.chunk_count;
  out.point_count = in.point_count;
  out.checksum = in.checksum;
  out.upload = in.upload;
  out.replace = in.replace;
  // Sizes beyond int stay out of range, so that TourViews::Check names them.
  out.views.camera.width = static_cast<int>(std::min<uint32_t>(in.camera.width, 1u << 30));
  out.views.camera.height = static_cast<int>(std::min<uint32_t>(in.camera.height, 1u << 30));
  out.views.camera.fx = in.camera.fx;
  out.views.camera.fy = in.camera.fy;
  out.views.camera.cx = in.camera.cx;
  out.views.camera.cy = in.camera.cy;
  // At most one pose past the limit is kept, so that a sample with millions of poses costs nothing more
  // and still fails TourViews::Check.
  const uint32_t count = std::min<uint32_t>(in.views._length, static_cast<uint32_t>(kMaxTourViews) + 1);
  out.views.world_from_camera.resize(count);
  for (uint32_t i = 0; i < count; ++i) {
    const smnet_proto_CameraPose& c = in.views._buffer[i];
    Rigid3d& pose = out.views.world_from_camera[i];
    // Assigned as sent, not normalised, so that TourViews::Check sees a rotation that is not a unit quaternion.
    pose.rotation = Eigen::Quaterniond(c.rotation[0], c.rotation[1], c.rotation[2], c.rotation[3]);
    pose.translation = Eigen::Vector3d(c.translation[0], c.translation[1], c.translation[2]);
  }
  return out;
}

void ToC(const TourStatus& in, smnet_proto_TourStatus* out, WriteScratch*) {
  CopyBounded(in.environment, "TourStatus.environment", out->environment);
  CopyBounded(in.tour, "TourStatus.tour", out->tour);
  out->state = static_cast<smnet_proto_TourState>(in.state);
  out->progress = in.progress;
  out->chunks_received = in.chunks_received;
  PointSequence(const_cast<uint32_t*>(in.missing_chunks.data()), in.missing_chunks.size(),
                "TourStatus.missing_chunks", &out->missing_chunks);
  out->reason = PointAt(in.reason);
  out->stamp_ns = in.stamp_ns;
  out->upload = in.upload;
  out->committed_points = in.committed_points;
  out->committed_checksum = in.committed_checksum;
}

TourStatus FromC(const smnet_proto_TourStatus& in) {
  TourStatus out;
  out.environment = FromBounded(in.environment);
  out.tour = FromBounded(in.tour);
  out.state = static_cast<TourState>(in.state);
  out.progress = in.progress;
  out.chunks_received = in.chunks_received;
  out.missing_chunks = FromSequence<uint32_t>(in.missing_chunks);
  out.reason = FromUnbounded(in.reason);
  out.stamp_ns = in.stamp_ns;
  out.upload = in.upload;
  out.committed_points = in.committed_points;
  out.committed_checksum = in.committed_checksum;
  return out;
}

void ToC(const ChangeReport& in, smnet_proto_ChangeReport* out, WriteScratch* scratch) {
  CopyBounded(in.environment, "ChangeReport.environment", out->environment);
  CopyBounded(in.tour_a, "ChangeReport.tour_a", out->tour_a);
  CopyBounded(in.tour_b, "ChangeReport.tour_b", out->tour_b);
  out->checksum_b = in.checksum_b;
  out->aligned = in.aligned;
  out->b_from_a_yaw = in.b_from_a_yaw;
  for (int i = 0; i < 3; ++i) out->b_from_a_translation[i] = in.b_from_a_translation[i];
  scratch->changes.assign(in.objects.size(), smnet_proto_ObjectChange{});
  for (size_t i = 0; i < in.objects.size(); ++i) {
    ToC(in.objects[i], Element("ChangeReport.objects", i), &scratch->changes[i]);
  }
  PointSequence(scratch->changes.data(), scratch->changes.size(), "ChangeReport.objects", &out->objects);
  out->stamp_ns = in.stamp_ns;
}

ChangeReport FromC(const smnet_proto_ChangeReport& in) {
  ChangeReport out;
  out.environment = FromBounded(in.environment);
  out.tour_a = FromBounded(in.tour_a);
  out.tour_b = FromBounded(in.tour_b);
  out.checksum_b = in.checksum_b;
  out.aligned = in.aligned;
  out.b_from_a_yaw = in.b_from_a_yaw;
  out.b_from_a_translation =
      Eigen::Vector3d(in.b_from_a_translation[0], in.b_from_a_translation[1], in.b_from_a_translation[2]);
  out.objects.reserve(in.objects._length);
  for (uint32_t i = 0; i < in.objects._length; ++i) out.objects.push_back(FromC(in.objects._buffer[i]));
  out.stamp_ns = in.stamp_ns;
  return out;
}

void ToC(const ObjectQuery& in, smnet_proto_ObjectQuery* out, WriteScratch*) {
  CopyBounded(in.client, "ObjectQuery.client", out->client);
  out->correlation_id = in.correlation_id;
  CopyBounded(in.environment, "ObjectQuery.environment", out->environment);
  out->kind = static_cast<smnet_proto_QueryKind>(in.kind);
  CopyBounded(in.label, "ObjectQuery.label", out->label);
  out->uid = in.uid;
  CopyBounded(in.since_tour, "ObjectQuery.since_tour", out->since_tour);
}

ObjectQuery FromC(const smnet_proto_ObjectQuery& in) {
  ObjectQuery out;
  out.client = FromBounded(in.client);
  out.correlation_id = in.correlation_id;
  out.environment = FromBounded(in.environment);
  out.kind = static_cast<QueryKind>(in.kind);
  out.label = FromBounded(in.label);
  out.uid = in.uid;
  out.since_tour = FromBounded(in.since_tour);
  return out;
}

void ToC(const ObjectQueryReply& in, smnet_proto_ObjectQueryReply* out, WriteScratch* scratch) {
  CopyBounded(in.client, "ObjectQueryReply.client", out->client);
  out->correlation_id = in.correlation_id;
  out->ok = in.ok;
  out->error = PointAt(in.error);
  scratch->locations.assign(in.objects.size(), smnet_proto_ObjectLocation{});
  for (size_t i = 0; i < in.objects.size(); ++i) {
    ToC(in.objects[i], Element("ObjectQueryReply.objects", i), &scratch->locations[i]);
  }
  PointSequence(scratch->locations.data(), scratch->locations.size(), "ObjectQueryReply.objects", &out->objects);
}

ObjectQueryReply FromC(const smnet_proto_ObjectQueryReply& in) {
  ObjectQueryReply out;
  out.client = FromBounded(in.client);
  out.correlation_id = in.correlation_id;
  out.ok = in.ok;
  out.error = FromUnbounded(in.error);
  out.objects.reserve(in.objects._length);
  for (uint32_t i = 0; i < in.objects._length; ++i) out.objects.push_back(FromC(in.objects._buffer[i]));
  return out;
}

void ToC(const ServerHealth& in, smnet_proto_ServerHealth* out, WriteScratch* scratch) {
  CopyBounded(in.server_id, "ServerHealth.server_id", out->server_id);
  out->version = PointAt(in.version);
  scratch->strings.clear();
  for (const std::string& model : in.models) scratch->strings.push_back(PointAt(model));
  PointSequence(scratch->strings.data(), scratch->strings.size(), "ServerHealth.models", &out->models);
  const size_t n = in.environments.size();
  scratch->names.reset(new char[n][kBoundedChars + 1]);
  for (size_t i = 0; i < n; ++i) {
    CopyBounded(in.environments[i], Element("ServerHealth.environments", i), scratch->names[i]);
  }
  PointSequence(scratch->names.get(), n, "ServerHealth.environments", &out->environments);
  out->queue_depth = in.queue_depth;
  out->queue_capacity = in.queue_capacity;
  out->started_ns = in.started_ns;
  out->stamp_ns = in.stamp_ns;
}

ServerHealth FromC(const smnet_proto_ServerHealth& in) {
  ServerHealth out;
  out.server_id = FromBounded(in.server_id);
  out.version = FromUnbounded(in.version);
  out.models.reserve(in.models._length);
  for (uint32_t i = 0; i < in.models._length; ++i) out.models.push_back(FromUnbounded(in.models._buffer[i]));
  out.environments.reserve(in.environments._length);
  for (uint32_t i = 0; i < in.environments._length; ++i) {
    out.environments.push_back(FromBounded(in.environments._buffer[i]));
  }
  out.queue_depth = in.queue_depth;
  out.queue_capacity = in.queue_capacity;
  out.started_ns = in.started_ns;
  out.stamp_ns = in.stamp_ns;
  return out;
}

}  // namespace smnet::proto
