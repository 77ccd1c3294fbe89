#include "server/service/service_options.h"

#include <limits>

#include "common/error.h"

namespace smnet::service {

void UploadLimits::Check() const {
  CheckOptionRange<int64_t>("UploadLimits", "max_chunk_bytes", max_chunk_bytes, 1024, int64_t{256} << 20);
  CheckOptionRange("UploadLimits", "max_chunks_per_tour", max_chunks_per_tour, 1, 1 << 20);
  CheckOptionRange("UploadLimits", "max_environments", max_environments, 1, 1 << 20);
  CheckOptionRange("UploadLimits", "max_tours_per_environment", max_tours_per_environment, 1, 1 << 30);
  CheckOptionPositive("UploadLimits", "max_tour_points", max_tour_points);
  CheckOptionPositive("UploadLimits", "commit_timeout_s", commit_timeout_s);
  CheckOptionPositive("UploadLimits", "upload_idle_s", upload_idle_s);
  CheckOptionPositive("UploadLimits", "max_detection_s", max_detection_s);
  CheckOptionPositive("UploadLimits", "abandoned_upload_s", abandoned_upload_s);
  CheckOptionRange<int64_t>("UploadLimits", "max_stored_bytes", max_stored_bytes, 0, std::numeric_limits<int64_t>::max());
  CheckOptionRange<int64_t>("UploadLimits", "max_environment_bytes", max_environment_bytes, 0,
                            std::numeric_limits<int64_t>::max());
  CheckOptionRange<int64_t>("UploadLimits", "min_free_bytes", min_free_bytes, 0, std::numeric_limits<int64_t>::max());
}

void ReadOptions(const OptionsNode& node, UploadLimits* options) {
  node.Get("max_chunk_bytes", &options->max_chunk_bytes);
  node.Get("max_chunks_per_tour", &options->max_chunks_per_tour);
  node.Get("max_environments", &options->max_environments);
  node.Get("max_tours_per_environment", &options->max_tours_per_environment);
  node.Get("max_tour_points", &options->max_tour_points);
  node.Get("commit_timeout_s", &options->commit_timeout_s);
  node.Get("upload_idle_s", &options->upload_idle_s);
  node.Get("max_detection_s", &options->max_detection_s);
  node.Get("abandoned_upload_s", &options->abandoned_upload_s);
  node.Get("max_stored_bytes", &options->max_stored_bytes);
  node.Get("max_environment_bytes", &options->max_environment_bytes);
  node.Get("min_free_bytes", &options->min_free_bytes);
}

void ServiceOptions::Check() const {
  if (data_dir.empty()) throw OptionsError("ServiceOptions.data_dir must not be empty");
  if (server_id.empty() || server_id.size() > 64) {
    throw OptionsError("ServiceOptions.server_id must have 1 to 64 characters, got '" + server_id + "'");
  }
  if (detector_model.empty()) throw OptionsError("ServiceOptions.detector_model must not be empty");
  if (matcher.empty()) throw OptionsError("ServiceOptions.matcher must be h-l2 or a matcher model file");
  CheckOptionRange("ServiceOptions", "tour_workers", tour_workers, 1, 64);
  CheckOptionRange("ServiceOptions", "detector_threads", detector_threads, 0, 1024);
  CheckOptionRange("ServiceOptions", "queue_capacity", queue_capacity, 1, 1 << 16);
  CheckOptionRange<int64_t>("ServiceOptions", "held_decoded_points", held_decoded_points, 0, int64_t{1} << 32);
  CheckOptionPositive("ServiceOptions", "health_period_s", health_period_s);
  CheckOptionRange("ServiceOptions", "status_period_s", status_period_s, 0.0, 60.0);
  limits.Check();
  decode.Check();
  change_step.Check();
}

void ReadOptions(const OptionsNode& node, ServiceOptions* options) {
  node.Get("data_dir", &options->data_dir);
  node.Get("server_id", &options->server_id);
  node.Get("detector_model", &options->detector_model);
  node.Get("detector_config", &options->detector_config);
  node.Get("detector_section", &options->detector_section);
  node.Get("matcher", &options->matcher);
  node.Get("tour_workers", &options->tour_workers);
  node.Get("detector_threads", &options->detector_threads);
  node.Get("queue_capacity", &options->queue_capacity);
  node.Get("held_decoded_points", &options->held_decoded_points);
  node.Get("stream_detection", &options->stream_detection);
  node.Get("health_period_s", &options->health_period_s);
  node.Get("status_period_s", &options->status_period_s);
  if (node.Has("limits")) LoadOptions(node.Child("limits"), &options->limits);
  if (node.Has("decode")) LoadOptions(node.Child("decode"), &options->decode);
  match::ChangeStepOptions& step = options->change_step;
  if (node.Has("geometry")) LoadOptions(node.Child("geometry"), &step.geometry);
  if (node.Has("alignment")) LoadOptions(node.Child("alignment"), &step.alignment);
  if (node.Has("registration")) LoadOptions(node.Child("registration"), &step.registration);
  if (node.Has("change")) LoadOptions(node.Child("change"), &step.change);
}

}  // namespace smnet::service
