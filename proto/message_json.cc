#include "proto/message_json.h"

#include "common/error.h"
#include "common/json_reader.h"

namespace smnet::proto {
namespace {

using nlohmann::json;

constexpr const char* kReportSchema = "smnet.change_report";
constexpr int kReportVersion = 1;

json Vector3ToJson(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json LocationToJson(const ObjectLocation& o) {
  json value{{"uid", o.uid},
             {"label", o.label},
             {"state", ObjectStateName(o.state)},
             {"present", o.present},
             {"now", BoxToJsonValue(o.now)},
             {"now_tour", o.now_tour},
             {"changed_tour", o.changed_tour},
             {"changed_ns", o.changed_ns}};
  if (o.has_was) {
    value["was"] = BoxToJsonValue(o.was);
    value["was_tour"] = o.was_tour;
  }
  return value;
}

}  // namespace

std::string ChangeReportToJson(const ChangeReport& report, int indent) {
  json objects = json::array();
  for (const ObjectChange& o : report.objects) {
    json value{{"uid", o.uid},
               {"label", o.label},
               {"state", ObjectStateName(o.state)},
               {"displacement", Vector3ToJson(o.displacement)},
               {"confidence", o.confidence}};
    if (o.has_before) value["before"] = BoxToJsonValue(o.before);
    if (o.has_after) value["after"] = BoxToJsonValue(o.after);
    objects.push_back(std::move(value));
  }
  const json doc{{"schema", kReportSchema},
                 {"version", kReportVersion},
                 {"environment", report.environment},
                 {"tour_a", report.tour_a},
                 {"tour_b", report.tour_b},
                 {"checksum_b", report.checksum_b},
                 {"aligned", report.aligned},
                 {"b_from_a", {{"yaw", report.b_from_a_yaw}, {"translation", Vector3ToJson(report.b_from_a_translation)}}},
                 {"stamp_ns", report.stamp_ns},
                 {"objects", std::move(objects)}};
  return doc.dump(indent);
}

ChangeReport ChangeReportFromJson(const std::string& text, const std::string& source) {
  const JsonReader reader(source);
  const json doc = reader.Parse(text);
  reader.CheckSchema(doc, kReportSchema, kReportVersion);
  ChangeReport report;
  report.environment = reader.String(reader.Field(doc, "$", "environment"), "$.environment");
  report.tour_a = reader.String(reader.Field(doc, "$", "tour_a"), "$.tour_a");
  report.tour_b = reader.String(reader.Field(doc, "$", "tour_b"), "$.tour_b");
  // Reports written before tours could be replaced read as checksum 0 (unknown).
  if (doc.contains("checksum_b")) {
    report.checksum_b = static_cast<uint32_t>(reader.Unsigned(doc["checksum_b"], "$.checksum_b"));
  }
  report.aligned = reader.Bool(reader.Field(doc, "$", "aligned"), "$.aligned");
  const json& b_from_a = reader.Field(doc, "$", "b_from_a");
  report.b_from_a_yaw = reader.Number(reader.Field(b_from_a, "$.b_from_a", "yaw"), "$.b_from_a.yaw");
  report.b_from_a_translation =
      reader.Vector3(reader.Field(b_from_a, "$.b_from_a", "translation"), "$.b_from_a.translation");
  report.stamp_ns = reader.Unsigned(reader.Field(doc, "$", "stamp_ns"), "$.stamp_ns");
  const json& objects = reader.Array(reader.Field(doc, "$", "objects"), "$.objects");
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string path = "$.objects[" + std::to_string(i) + "]";
    const json& o = objects[i];
    ObjectChange change;
    change.uid = reader.Unsigned(reader.Field(o, path, "uid"), path + ".uid");
    change.label = reader.String(reader.Field(o, path, "label"), path + ".label");
    try {
      change.state = ObjectStateFromName(reader.String(reader.Field(o, path, "state"), path + ".state"));
    } catch (const InputError& e) {
      reader.Fail(path + ".state", e.what());
    }
    change.has_before = o.contains("before");
    if (change.has_before) change.before = reader.Box(o["before"], path + ".before");
    change.has_after = o.contains("after");
    if (change.has_after) change.after = reader.Box(o["after"], path + ".after");
    change.displacement = reader.Vector3(reader.Field(o, path, "displacement"), path + ".displacement");
    change.confidence = reader.Number(reader.Field(o, path, "confidence"), path + ".confidence");
    report.objects.push_back(std::move(change));
  }
  return report;
}

std::string QueryReplyToJson(const ObjectQueryReply& reply, int indent) {
  json objects = json::array();
  for (const ObjectLocation& o : reply.objects) objects.push_back(LocationToJson(o));
  const json doc{{"schema", "smnet.query_reply"},
                 {"version", 1},
                 {"client", reply.client},
                 {"correlation_id", reply.correlation_id},
                 {"ok", reply.ok},
                 {"error", reply.error},
                 {"objects", std::move(objects)}};
  return doc.dump(indent);
}

std::string TourStatusToJson(const TourStatus& status, int indent) {
  const json doc{{"schema", "smnet.tour_status"},
                 {"version", 1},
                 {"environment", status.environment},
                 {"tour", status.tour},
                 {"state", TourStateName(status.state)},
                 {"progress", status.progress},
                 {"chunks_received", status.chunks_received},
                 {"missing_chunks", status.missing_chunks},
                 {"reason", status.reason},
                 {"stamp_ns", status.stamp_ns},
                 {"upload", status.upload},
                 {"committed_points", status.committed_points},
                 {"committed_checksum", status.committed_checksum}};
  return doc.dump(indent);
}

}  // namespace smnet::proto
