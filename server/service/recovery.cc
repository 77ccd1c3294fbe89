#include "server/service/recovery.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <system_error>
#include <utility>

#include "common/error.h"

namespace smnet::service {

using proto::TourState;

Environments LoadEnvironments(TourStore* store, const DecodeLimits& decode) {
  Environments environments;
  store->DeleteInterruptedWrites();
  for (const StoredTour& stored : store->Scan()) {
    Environment& env = environments[stored.env.str()];
    Tour& tour = env.tours[stored.tour.str()];
    if (stored.commit) env.last_order = std::max(env.last_order, stored.commit->order);
    // A commit.json that cannot be read still says the tour was accepted: such a tour is never forgotten.
    std::error_code ignored;
    tour.accepted = stored.commit.has_value() ||
                    std::filesystem::exists(
                        std::filesystem::path(store->TourDir(stored.env, stored.tour)) / "commit.json", ignored);
    // The owner of an upload in progress gets upload_idle_s to come back, and abandoned_upload_s starts again.
    tour.last_heard = Clock::now();
    if (stored.failure) {
      tour.state = TourState::kFailed;
      tour.reason = *stored.failure;
      continue;
    }
    tour.commit = stored.commit;
    tour.upload = stored.commit ? std::optional<uint64_t>(stored.commit->commit.upload) : stored.upload;
    tour.has_detections = stored.has_detections;
    if (stored.done) {
      tour.state = TourState::kDone;  // applied by ReplayEnvironment, in order
      continue;
    }
    // Chunk records of tours not done: their checksums and sizes, re-checked from the files.
    for (uint32_t index : stored.chunks) {
      try {
        const std::vector<uint8_t> payload = store->ReadChunk(stored.env, stored.tour, index);
        const FrameInfo info =
            PeekFrame(payload.data(), payload.size(), decode,
                      stored.env.str() + "/" + stored.tour.str() + " chunk " + std::to_string(index));
        tour.chunks[index] = {Crc32(payload.data(), payload.size()), payload.size(), info.num_points};
      } catch (const Error& e) {
        spdlog::warn("{}", e.what());
      }
    }
    tour.state = stored.commit ? TourState::kQueued : TourState::kReceiving;
    // Detection keeps no partial results, so its progress starts again from 0: the status says why.
    if (stored.commit) {
      tour.reason = stored.has_detections ? "queued again after a server restart; its detections were kept"
                                          : "queued again after a server restart; detection starts over";
    }
  }
  for (auto& [env_name, env] : environments) {
    env.uid_floor = store->SupersededMaxUid(EnvId(env_name));
    env.stored_bytes = store->EnvironmentBytes(EnvId(env_name));
    ReplayEnvironment(*store, env_name, &env);
    spdlog::info("{}: {} done tours, {} queued, {} known objects", env_name, env.done_tours.size(), env.queue.size(),
                 env.history.max_uid());
  }
  return environments;
}

void ReplayEnvironment(const TourStore& store, const std::string& env_name, Environment* env) {
  env->history = ObjectHistory();
  env->done_tours.clear();
  env->latest_map.reset();
  env->env_from_latest = Yaw3d();
  env->latest_report.reset();
  env->queue.clear();
  std::vector<std::pair<int64_t, std::string>> ordered;
  for (const auto& [name, tour] : env->tours) {
    if (tour.commit && tour.state != TourState::kFailed) ordered.emplace_back(tour.commit->order, name);
  }
  std::sort(ordered.begin(), ordered.end());
  const EnvId env_id(env_name);
  for (const auto& [order, name] : ordered) {
    Tour& tour = env->tours[name];
    if (tour.state == TourState::kQueued) {
      env->queue.push_back(name);
      continue;
    }
    try {
      ObjectMap map = store.ReadMap(env_id, TourId(name));
      proto::ChangeReport report = store.ReadReport(env_id, TourId(name));
      const Yaw3d b_from_a(report.b_from_a_yaw, report.b_from_a_translation);
      env->Complete(name, std::move(map), std::move(report), b_from_a);
    } catch (const Error& e) {
      tour.state = TourState::kFailed;
      tour.reason = std::string("stored result unreadable: ") + e.what();
      spdlog::error("{}/{}: {}", env_name, name, tour.reason);
    }
  }
}

}  // namespace smnet::service
