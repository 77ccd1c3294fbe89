#include "server/service/service.h"

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/ids.h"
#include "server/service/environment_state.h"
#include "server/service/recovery.h"
#include "server/service/tour_intake.h"
#include "server/service/tour_scheduler.h"
#include "server/service/tour_store.h"

namespace smnet::service {
namespace {

using proto::TourState;

// Thrown from the detection progress callback to abandon a tour when the service stops.
struct Cancelled {};

}  // namespace

// The service's parts under its one lock: the intake state machine (tour_intake.h) feeds the environments'
// queues, recovery (recovery.h) rebuilds them at start, the scheduler (tour_scheduler.h) hands their work
// to the workers, and each worker runs the pipeline (Process: detection, then the change step of
// tour_pipeline.h) without the lock.
struct Service::Impl {
  ServiceOptions options;
  Outbox* outbox;
  TourStore store;
  std::vector<std::unique_ptr<TourStages>> stages;
  std::vector<std::string> class_names;
  std::vector<std::string> model_versions;
  uint64_t started_ns = proto::NowNs();

  mutable std::mutex mutex;
  mutable std::condition_variable work_changed;
  Environments environments;
  TourIntake intake;
  TourScheduler scheduler;
  std::vector<std::thread> workers;

  Impl(const ServiceOptions& o, Outbox* box)
      : options(o),
        outbox(box),
        store(o.data_dir),
        intake(o, &store, &environments,
               {[this] { return stages.front()->StartStream(); }, [this] { work_changed.notify_all(); }}) {}

  void Send(Pending& pending) {
    for (const proto::TourStatus& s : pending.statuses) outbox->Status(s);
    for (const proto::ChangeReport& r : pending.reports) outbox->Report(r);
    for (const std::string& environment : pending.forgotten) outbox->Forget(environment);
    pending = {};
  }

  // Runs some of the ready windows of the stream of tour `name` (its environment marked running).
  void AdvanceStream(const std::string& env_name, const std::string& name, std::unique_lock<std::mutex>& lock) {
    const std::shared_ptr<TourStream> stream = environments[env_name].tours[name].stream;
    lock.unlock();
    bool more = false;
    std::string failure;
    try {
      more = stream->RunReady();
    } catch (const std::exception& e) {
      failure = e.what();
    }
    lock.lock();
    Environment& env = environments[env_name];
    const auto it = env.tours.find(name);
    if (it != env.tours.end() && it->second.stream == stream) {
      if (!failure.empty()) {
        spdlog::warn("{}/{}: detection while receiving stopped ({}); the tour is detected whole at its commit",
                     env_name, name, failure);
        it->second.stream.reset();
      }
      it->second.stream_ready = more;
    }
  }

  void WorkerLoop(TourStages* worker_stages) {
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      std::optional<TourScheduler::Job> job;
      work_changed.wait(lock, [&] {
        return intake.stopping() || (job = scheduler.Next(&environments)).has_value();
      });
      if (intake.stopping()) {
        if (job) environments[job->environment].running = false;
        return;
      }
      if (job->stream) {
        AdvanceStream(job->environment, job->tour, lock);
      } else {
        lock.unlock();
        Process(job->environment, job->tour, *worker_stages);
        lock.lock();
      }
      environments[job->environment].running = false;
      work_changed.notify_all();
    }
  }

  // A tour's cloud: its chunks in order, each from `held` when there, else read from disk and decoded.
  PointCloud LoadCloud(const EnvId& env, const TourId& tour, uint32_t chunk_count,
                       const std::map<uint32_t, std::shared_ptr<const PointCloud>>& held = {}) const {
    PointCloud cloud;
    for (uint32_t index = 0; index < chunk_count; ++index) {
      if (const auto it = held.find(index); it != held.end()) {
        cloud.Append(*it->second);
        continue;
      }
      const std::vector<uint8_t> payload = store.ReadChunk(env, tour, index);
      cloud.Append(DecodePointCloud(payload.data(), payload.size(), options.decode,
                                    env.str() + "/" + tour.str() + " chunk " + std::to_string(index)));
    }
    return cloud;
  }

  void SetState(const std::string& env_name, const std::string& name, TourState state, float progress, bool throttle) {
    Pending pending;
    {
      std::lock_guard<std::mutex> guard(mutex);
      Tour& tour = environments[env_name].tours[name];
      tour.state = state;
      tour.progress = progress;
      intake.Announce(env_name, name, tour, pending, throttle);
    }
    Send(pending);
  }

  void Process(const std::string& env_name, const std::string& name, TourStages& worker_stages) {
    const EnvId env_id(env_name);
    const TourId tour_id(name);
    Pending pending;
    try {
      bool has_detections;
      uint32_t chunk_count, checksum;
      // The camera poses of this tour and of the previous one, for the change step's sight lines.
      TourViews views_a, views_b;
      std::map<uint32_t, std::shared_ptr<const PointCloud>> held;
      std::shared_ptr<TourStream> stream;
      int64_t tour_points = 0;
      {
        std::lock_guard<std::mutex> guard(mutex);
        Tour& tour = environments[env_name].tours[name];
        has_detections = tour.has_detections;
        chunk_count = tour.commit->commit.chunk_count;
        checksum = tour.commit->commit.checksum;
        views_b = tour.commit->commit.views;
        held.swap(tour.decoded);  // released once the cloud is built
        stream = std::move(tour.stream);
        tour.stream_ready = false;
        for (const auto& [index, record] : tour.chunks) tour_points += static_cast<int64_t>(record.points);
      }
      // The stream saw every chunk when each was held decoded and it holds their points.
      if (stream && (held.size() != chunk_count || stream->points() != tour_points)) stream.reset();
      // The detector's detections go to the change step as they are; the stored copy (the checkpoint of
      // the slow stage) is read back only after a restart.
      std::vector<detect::Detection> detections;
      std::optional<PointCloud> cloud;
      if (has_detections) {
        detections = MapToDetections(store.ReadDetections(env_id, tour_id), worker_stages.class_names());
      } else {
        SetState(env_name, name, TourState::kDetecting, 0.0f, false);
        if (!stream) {
          cloud = LoadCloud(env_id, tour_id, chunk_count, held);
          held.clear();
        }
        const auto start = Clock::now();
        const std::function<void(double)> progress = [&](double fraction) {
          {
            std::lock_guard<std::mutex> guard(mutex);
            if (intake.stopping()) throw Cancelled{};
          }
          const double spent = SecondsSince(start);
          if (spent > options.limits.max_detection_s) {
            std::ostringstream why;
            why << "detection ran past limits.max_detection_s (" << options.limits.max_detection_s << " s) with "
                << static_cast<int>(100.0 * fraction) << "% of the windows of " << tour_points
                << " points done; split the tour into smaller ones";
            throw InputError(why.str());
          }
          SetState(env_name, name, TourState::kDetecting, static_cast<float>(fraction), true);
        };
        detections = stream ? stream->Finish(progress) : worker_stages.Detect(*cloud, progress);
        stream.reset();
        store.WriteDetections(env_id, tour_id,
                              DetectionsToMap(env_id, tour_id, detections, worker_stages.class_names()));
        const auto candidates = std::count_if(detections.begin(), detections.end(),
                                              [](const detect::Detection& d) { return d.candidate; });
        spdlog::info("{}/{}: {} objects and {} candidates detected in {} points ({:.1f} s after the commit)", env_name,
                     name, static_cast<int64_t>(detections.size()) - candidates, candidates, tour_points,
                     std::chrono::duration<double>(Clock::now() - start).count());
      }
      SetState(env_name, name, TourState::kMatching, 0.0f, false);
      std::optional<ObjectMap> previous;
      uint64_t max_uid;
      uint32_t previous_chunks = 0;
      {
        std::lock_guard<std::mutex> guard(mutex);
        Environment& env = environments[env_name];
        previous = env.latest_map;
        max_uid = env.max_uid();
        if (previous) {
          const proto::TourCommit& previous_commit = env.tours[previous->tour.str()].commit->commit;
          previous_chunks = previous_commit.chunk_count;
          views_a = previous_commit.views;
        }
      }
      // Both tours' clouds, read from their chunks, for the change step's alignment and evidence.
      const auto start = Clock::now();
      std::optional<match::TourGeometry> geometry_a, geometry_b;
      if (previous) {
        const match::TourGeometryOptions& geometry = options.change_step.geometry;
        geometry_a.emplace(LoadCloud(env_id, previous->tour, previous_chunks), geometry, views_a);
        geometry_b.emplace(cloud ? std::move(*cloud) : LoadCloud(env_id, tour_id, chunk_count, held), geometry,
                           views_b);
      }
      cloud.reset();
      held.clear();
      const match::Reidentifier reidentify = [&](const std::vector<detect::Detection>& a,
                                                 const std::vector<detect::Detection>& b) {
        return worker_stages.Match(a, b);
      };
      MatchedTour matched = MatchTour(previous ? &*previous : nullptr, env_id, tour_id, detections,
                                      worker_stages.class_names(), reidentify, options.change_step,
                                      geometry_a ? &*geometry_a : nullptr, geometry_b ? &*geometry_b : nullptr,
                                      max_uid, proto::NowNs());
      // Which tours' places were judged along their camera poses' sight lines, not by point coverage.
      const auto seen_from = [](const std::optional<match::TourGeometry>& g) {
        return g && g->has_views() ? "poses" : "points";
      };
      spdlog::info("{}/{}: change step in {:.2f} s (what each tour saw from its {} / {})", env_name, name,
                   std::chrono::duration<double>(Clock::now() - start).count(), seen_from(geometry_a),
                   seen_from(geometry_b));
      matched.report.checksum_b = checksum;
      store.WriteResult(env_id, tour_id, matched.map, matched.report);
      std::lock_guard<std::mutex> guard(mutex);
      Environment& env = environments[env_name];
      pending.reports.push_back(matched.report);
      env.Complete(name, std::move(matched.map), std::move(matched.report), matched.b_from_a);
      env.queue.pop_front();
      spdlog::info("{}/{}: done, {}", env_name, name, pending.reports.back().tour_a.empty()
                                                          ? "first tour of the environment"
                                                          : "matched against " + pending.reports.back().tour_a);
      intake.Announce(env_name, name, env.tours[name], pending, false);
    } catch (const Cancelled&) {
      spdlog::info("{}/{}: detection abandoned for shutdown; the tour stays queued", env_name, name);
      std::lock_guard<std::mutex> guard(mutex);
      environments[env_name].tours[name].state = TourState::kQueued;
      return;
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> guard(mutex);
      Environment& env = environments[env_name];
      env.queue.pop_front();
      intake.Fail(env_name, name, env.tours[name], e.what(), pending);
    }
    Send(pending);
#if defined(__GLIBC__)
    // The tour's clouds, windows and geometry (hundreds of MiB for 2M points) were freed; glibc keeps freed
    // heap pages resident until told, so an idle environment would hold what its last tour needed.
    malloc_trim(0);
#endif
  }
};

Service::Service(const ServiceOptions& options, const StagesFactory& make_stages, Outbox* outbox) {
  options.Check();
  impl_ = std::make_unique<Impl>(options, outbox);
  for (int i = 0; i < options.tour_workers; ++i) impl_->stages.push_back(make_stages());
  impl_->class_names = impl_->stages.front()->class_names();
  impl_->model_versions = ModelVersions(options);
  impl_->environments = LoadEnvironments(&impl_->store, options.decode);
  for (const proto::ChangeReport& report : LatestReports()) outbox->Report(report);
  for (const proto::TourStatus& status : Statuses()) outbox->Status(status);
  for (int i = 0; i < options.tour_workers; ++i) {
    TourStages* stages = impl_->stages[static_cast<size_t>(i)].get();
    impl_->workers.emplace_back([this, stages] { impl_->WorkerLoop(stages); });
  }
}

Service::~Service() { Stop(); }

void Service::Stop() {
  {
    std::lock_guard<std::mutex> guard(impl_->mutex);
    impl_->intake.Stop();
  }
  impl_->work_changed.notify_all();
  for (std::thread& worker : impl_->workers) {
    if (worker.joinable()) worker.join();
  }
}

void Service::OnChunk(const proto::TourChunk& chunk) {
  Impl& s = *impl_;
  if (!IsValidName(chunk.environment) || !IsValidName(chunk.tour)) {
    spdlog::warn("chunk {} of '{}'/'{}' dropped: environment and tour ids are 1-64 characters of [A-Za-z0-9_.-]",
                 chunk.index, chunk.environment, chunk.tour);
    return;
  }
  Pending pending;
  std::shared_ptr<TourStream> stream;
  bool taken;
  {
    std::lock_guard<std::mutex> guard(s.mutex);
    taken = s.intake.Open(chunk, &stream, pending);
  }
  if (taken) {  // else refused (a limit, another upload, other content) or not needed; the statuses say why
    TourIntake::Decoded decoded = s.intake.Decode(chunk, std::move(stream));
    std::lock_guard<std::mutex> guard(s.mutex);
    s.intake.File(chunk, std::move(decoded), pending);
  }
  s.Send(pending);
}

void Service::OnCommit(const proto::TourCommit& commit) {
  Impl& s = *impl_;
  if (!IsValidName(commit.environment) || !IsValidName(commit.tour)) {
    spdlog::warn("commit of '{}'/'{}' dropped: environment and tour ids are 1-64 characters of [A-Za-z0-9_.-]",
                 commit.environment, commit.tour);
    return;
  }
  Pending pending;
  {
    std::lock_guard<std::mutex> guard(s.mutex);
    s.intake.OnCommit(commit, pending);
  }
  s.Send(pending);
}

void Service::Tick() {
  Impl& s = *impl_;
  Pending pending;
  {
    std::lock_guard<std::mutex> guard(s.mutex);
    s.intake.Tick(pending);
  }
  s.Send(pending);
}

proto::ObjectQueryReply Service::OnQuery(const proto::ObjectQuery& query) const {
  const Impl& s = *impl_;
  proto::ObjectQueryReply reply;
  reply.client = query.client;
  reply.correlation_id = query.correlation_id;
  std::lock_guard<std::mutex> guard(s.mutex);
  const auto env_it = s.environments.find(query.environment);
  if (env_it == s.environments.end() || env_it->second.done_tours.empty()) {
    reply.error = env_it == s.environments.end()
                      ? "unknown environment '" + query.environment + "'"
                      : "environment '" + query.environment + "' has no processed tour yet";
    return reply;
  }
  const Environment& env = env_it->second;
  const Yaw3d latest_from_env = env.env_from_latest.Inverse();
  switch (query.kind) {
    case proto::QueryKind::kLabel: {
      if (std::find(s.class_names.begin(), s.class_names.end(), query.label) == s.class_names.end()) {
        std::string known;
        for (const std::string& name : s.class_names) known += (known.empty() ? "" : ", ") + name;
        reply.error = "unknown label '" + query.label + "' (the detector's classes: " + known + ")";
        return reply;
      }
      reply.objects = env.history.ByLabel(query.label, latest_from_env);
      break;
    }
    case proto::QueryKind::kUid:
      if (!env.history.Has(query.uid)) {
        reply.error = "environment '" + query.environment + "' has no object with uid " + std::to_string(query.uid);
        return reply;
      }
      reply.objects.push_back(env.history.Locate(query.uid, latest_from_env));
      break;
    case proto::QueryKind::kChangesSince: {
      const auto it = std::find(env.done_tours.begin(), env.done_tours.end(), query.since_tour);
      if (it == env.done_tours.end()) {
        reply.error = "environment '" + query.environment + "' has no processed tour '" + query.since_tour + "'";
        return reply;
      }
      reply.objects = env.history.ChangedSince(it - env.done_tours.begin() + 1, latest_from_env);
      break;
    }
  }
  reply.ok = true;
  return reply;
}

proto::ServerHealth Service::Health() const {
  const Impl& s = *impl_;
  proto::ServerHealth health;
  health.server_id = s.options.server_id;
  health.version = SMNET_VERSION;
  health.models = s.model_versions;
  health.queue_capacity = static_cast<uint32_t>(s.options.queue_capacity);
  health.started_ns = s.started_ns;
  health.stamp_ns = proto::NowNs();
  std::lock_guard<std::mutex> guard(s.mutex);
  health.queue_depth = static_cast<uint32_t>(ActiveTours(s.environments));
  for (const auto& [name, env] : s.environments) health.environments.push_back(name);
  return health;
}

std::vector<proto::ChangeReport> Service::LatestReports() const {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  std::vector<proto::ChangeReport> reports;
  for (const auto& [name, env] : impl_->environments) {
    if (env.latest_report) reports.push_back(*env.latest_report);
  }
  return reports;
}

std::vector<proto::TourStatus> Service::Statuses() const {
  std::lock_guard<std::mutex> guard(impl_->mutex);
  std::vector<proto::TourStatus> statuses;
  for (auto& [env_name, env] : impl_->environments) {
    for (auto& [name, tour] : env.tours) statuses.push_back(impl_->intake.MakeStatus(env_name, name, tour));
  }
  return statuses;
}

bool Service::WaitIdle(std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  return impl_->work_changed.wait_for(lock, timeout, [&] {
    if (ActiveTours(impl_->environments) > 0) return false;
    for (const auto& [name, env] : impl_->environments) {
      if (env.running) return false;
    }
    return true;
  });
}

}  // namespace smnet::service
