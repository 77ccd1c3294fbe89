// Internal to proto/: for each message of proto/messages.h its DDS topic (name, generated type, QoS) and
// the conversions between the C sample idlc generates from proto/smnet.idl and the C++ message.
//
// QoS of each topic (the same on the topic, its writers and its readers; docs/protocol.md has the table):
//
//   topic                    key                          QoS profile
//   smnet/TourChunk          environment, tour, index     kStream
//   smnet/TourCommit         environment, tour            kStream
//   smnet/ObjectQuery        client, correlation_id       kStream
//   smnet/ObjectQueryReply   client, correlation_id       kStream
//   smnet/TourStatus         environment, tour            kLatest
//   smnet/ChangeReport       environment                  kLatest
//   smnet/ServerHealth       server_id                    kLatestWithLease
//
//   kStream: RELIABLE with max_blocking_time = BusOptions::max_blocking_s, KEEP_ALL history, VOLATILE:
//     every message reaches every reader matched when it was written, none reaches a later reader; a
//     write blocks while the writer holds Internal/Watermarks/WhcHigh unacknowledged bytes.
//   kLatest: RELIABLE (same max_blocking_time), TRANSIENT_LOCAL, KEEP_LAST 1 per instance, and a
//     durability_service of KEEP_LAST 1 with unlimited samples and instances: a reader that joins late
//     gets the latest sample of every instance. The durability_service history is what bounds a late
//     joiner's share of a TRANSIENT_LOCAL writer's history in Cyclone 0.10; its default (KEEP_LAST 1)
//     happens to match, so it is set explicitly rather than left to the default.
//   kLatestWithLease: kLatest plus liveliness AUTOMATIC with a kHealthLeaseS lease, so a reader stops
//     counting a writer whose process died kHealthLeaseS after its last sign of life.
//
// No topic limits sample size or count: a TourChunk is one sample of up to a few MiB, fragmented by
// Cyclone into FragmentSize pieces (configs/cyclonedds.xml).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <dds/dds.h>

#include "proto/messages.h"
#include "smnet.h"

namespace smnet::proto {

enum class QosProfile { kStream, kLatest, kLatestWithLease };

// The liveliness lease of kLatestWithLease writers and readers, seconds.
constexpr double kHealthLeaseS = 5.0;

// Characters a bounded IDL string (string<64>) holds; its C array has one more for the terminator.
constexpr size_t kBoundedChars = 64;

struct QosDeleter {
  void operator()(dds_qos_t* qos) const { dds_delete_qos(qos); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

// The QoS of `profile`, for a topic and its writers and readers; max_blocking_s in seconds.
QosPtr MakeQos(QosProfile profile, double max_blocking_s);

// Topic<M>: the C sample type, topic name, descriptor and QoS profile of message M.
template <typename M>
struct Topic;

template <>
struct Topic<TourChunk> {
  using Sample = smnet_proto_TourChunk;
  static constexpr const char* kName = "smnet/TourChunk";
  static constexpr const dds_topic_descriptor_t* kDescriptor = &smnet_proto_TourChunk_desc;
  static constexpr QosProfile kQos = QosProfile::kStream;
};

template <>
struct Topic<TourCommit> {
  using Sample = smnet_proto_TourCommit;
  static constexpr const char* kName = "smnet/TourCommit";
  static constexpr const dds_topic_descriptor_t* kDescriptor = &smnet_proto_TourCommit_desc;
  static constexpr QosProfile kQos = QosProfile::kStream;
};

template <>
struct Topic<TourStatus> {
  using Sample = smnet_proto_TourStatus;
  static constexpr const char* kName = "smnet/TourStatus";
  static constexpr const dds_topic_descriptor_t* kDescriptor = &smnet_proto_TourStatus_desc;
  static constexpr QosProfile kQos = QosProfile::kLatest;
};

template <>
struct Topic<ChangeReport> {
  using Sample = smnet_proto_ChangeReport;
  static constexpr const char* kName = "smnet/ChangeReport";
  static constexpr const dds_topic_descriptor_t* kDescriptor = &smnet_proto_ChangeReport_desc;
  static constexpr QosProfile kQos = QosProfile::kLatest;
};

template <>
struct Topic<ObjectQuery> {
  using Sample = smnet_proto_ObjectQuery;
  static constexpr const char* kName = "smnet/ObjectQuery";
  static constexpr const dds_topic_descriptor_t* kDescriptor = &smnet_proto_ObjectQuery_desc;
  static constexpr QosProfile kQos = QosProfile::kStream;
};

template <>
struct Topic<ObjectQueryReply> {
  using Sample = smnet_proto_ObjectQueryReply;
  static constexpr const char* kName = "smnet/ObjectQueryReply";
  static constexpr const dds_topic_descriptor_t* kDescriptor = &smnet_proto_ObjectQueryReply_desc;
  static constexpr QosProfile kQos = QosProfile::kStream;
};

template <>
struct Topic<ServerHealth> {
  using Sample = smnet_proto_ServerHealth;
  static constexpr const char* kName = "smnet/ServerHealth";
  static constexpr const dds_topic_descriptor_t* kDescriptor = &smnet_proto_ServerHealth_desc;
  static constexpr QosProfile kQos = QosProfile::kLatestWithLease;
};

// The arrays a C sample built for one write points into, besides the message's own buffers.
struct WriteScratch {
  std::vector<smnet_proto_ObjectChange> changes;
  std::vector<smnet_proto_CameraPose> poses;
  std::vector<smnet_proto_ObjectLocation> locations;
  std::vector<char*> strings;
  std::unique_ptr<char[][kBoundedChars + 1]> names;
};

// ToC fills `out` for one write of `in` without copying payloads or unbounded strings: `out` points into
// `in` and `scratch`, which must outlive the write. Throws InputError naming the field ("TourChunk.tour")
// when a bounded string is longer than kBoundedChars or a sequence longer than 2^32 - 1.
void ToC(const TourChunk& in, smnet_proto_TourChunk* out, WriteScratch* scratch);
void ToC(const TourCommit& in, smnet_proto_TourCommit* out, WriteScratch* scratch);
void ToC(const TourStatus& in, smnet_proto_TourStatus* out, WriteScratch* scratch);
void ToC(const ChangeReport& in, smnet_proto_ChangeReport* out, WriteScratch* scratch);
void ToC(const ObjectQuery& in, smnet_proto_ObjectQuery* out, WriteScratch* scratch);
void ToC(const ObjectQueryReply& in, smnet_proto_ObjectQueryReply* out, WriteScratch* scratch);
void ToC(const ServerHealth& in, smnet_proto_ServerHealth* out, WriteScratch* scratch);

// FromC copies a received sample (Cyclone has already checked its bounds and enum values).
TourChunk FromC(const smnet_proto_TourChunk& in);
TourCommit FromC(const smnet_proto_TourCommit& in);
TourStatus FromC(const smnet_proto_TourStatus& in);
ChangeReport FromC(const smnet_proto_ChangeReport& in);
ObjectQuery FromC(const smnet_proto_ObjectQuery& in);
ObjectQueryReply FromC(const smnet_proto_ObjectQueryReply& in);
ServerHealth FromC(const smnet_proto_ServerHealth& in);

}  // namespace smnet::proto
