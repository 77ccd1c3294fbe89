#include "server/service/viewer_points.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <utility>

#include <spdlog/spdlog.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/ids.h"
#include "common/point_cloud.h"

namespace smnet::service {
namespace {

std::string KeyOf(const proto::ChangeReport& report) {
  return report.environment + "/" + report.tour_b + "/" + std::to_string(report.checksum_b);
}

}  // namespace

ViewerPoints::ViewerPoints(std::string data_dir, int max_points, int max_environments)
    : store_(std::move(data_dir)),
      max_points_(std::max(1, max_points)),
      max_environments_(static_cast<size_t>(std::max(1, max_environments))),
      thread_([this] { Run(); }) {}

ViewerPoints::~ViewerPoints() {
  {
    std::lock_guard<std::mutex> guard(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ViewerPoints::Warm(const proto::ChangeReport& report) {
  std::lock_guard<std::mutex> guard(mutex_);
  Request(report, false);
}

HttpReply ViewerPoints::Get(const proto::ChangeReport& report) {
  std::shared_future<Encoded> encoded;
  {
    std::lock_guard<std::mutex> guard(mutex_);
    encoded = Request(report, true);
  }
  const Encoded& done = encoded.get();
  if (!done.error.empty()) throw Error(done.error);
  return done.reply;
}

bool ViewerPoints::Cached(const proto::ChangeReport& report) const {
  std::lock_guard<std::mutex> guard(mutex_);
  const auto found = cache_.find(report.environment);
  return found != cache_.end() && found->second.key == KeyOf(report) &&
         found->second.encoded.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
}

std::shared_future<ViewerPoints::Encoded> ViewerPoints::Request(const proto::ChangeReport& report, bool urgent) {
  const std::string key = KeyOf(report);
  const auto found = cache_.find(report.environment);
  if (found != cache_.end() && found->second.key == key) {
    found->second.used = ++uses_;
    if (urgent) {
      // A queued warming of this key moves ahead of the others, so that the page waits for its own tour only.
      const auto queued = std::find_if(queue_.begin(), queue_.end(), [&](const Job& job) { return job.key == key; });
      if (queued != queue_.end() && queued != queue_.begin()) {
        Job job = std::move(*queued);
        queue_.erase(queued);
        queue_.push_front(std::move(job));
      }
    }
    return found->second.encoded;
  }
  Job job{report, key, {}};
  std::shared_future<Encoded> encoded = job.promise.get_future().share();
  cache_[report.environment] = Entry{key, encoded, ++uses_};
  // The least recently used environment goes; a page still waiting for it keeps its own future.
  if (cache_.size() > max_environments_) {
    cache_.erase(std::min_element(cache_.begin(), cache_.end(),
                                  [](const auto& a, const auto& b) { return a.second.used < b.second.used; }));
  }
  if (urgent) {
    queue_.push_front(std::move(job));
  } else {
    queue_.push_back(std::move(job));
  }
  wake_.notify_one();
  return encoded;
}

void ViewerPoints::Run() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
    if (stop_) return;
    Job job = std::move(queue_.front());
    queue_.pop_front();
    lock.unlock();
    Encoded encoded;
    try {
      encoded.reply = Encode(job.report);
    } catch (const std::exception& e) {
      spdlog::warn("viewer: the points of {} are not available: {}", job.key, e.what());
      encoded.error = e.what();
    }
    lock.lock();
    if (!encoded.error.empty()) {
      // Forgotten before the waiters hear of it, so that their next call tries again.
      const auto found = cache_.find(job.report.environment);
      if (found != cache_.end() && found->second.key == job.key) cache_.erase(found);
    }
    job.promise.set_value(std::move(encoded));
  }
}

HttpReply ViewerPoints::Encode(const proto::ChangeReport& report) const {
  const EnvId env(report.environment);
  const TourId tour(report.tour_b);
  const std::optional<StoredCommit> commit = store_.ReadCommit(env, tour);
  if (!commit) throw Error("the data directory holds no committed tour " + report.environment + "/" + report.tour_b);
  PointCloud cloud;
  for (uint32_t i = 0; i < commit->commit.chunk_count; ++i) {
    const std::vector<uint8_t> payload = store_.ReadChunk(env, tour, i);
    cloud.Append(DecodePointCloud(payload.data(), payload.size(), DecodeLimits(),
                                  report.environment + "/" + report.tour_b + " chunk " + std::to_string(i)));
  }

  const size_t stride = std::max<size_t>(1, (cloud.size() + max_points_ - 1) / static_cast<size_t>(max_points_));
  const uint32_t n = static_cast<uint32_t>((cloud.size() + stride - 1) / stride);
  std::string body("SMPT", 4);
  body.reserve(8 + 15 * static_cast<size_t>(n));
  body.append(reinterpret_cast<const char*>(&n), 4);
  for (size_t i = 0; i < cloud.size(); i += stride) body.append(reinterpret_cast<const char*>(cloud.positions[i].data()), 12);
  for (size_t i = 0; i < cloud.size(); i += stride) {
    const Rgb c = cloud.HasColors() ? cloud.colors[i] : Rgb(180, 180, 180);
    body.append(reinterpret_cast<const char*>(c.data()), 3);
  }
  return HttpReply{200, "application/octet-stream", std::move(body)};
}

}  // namespace smnet::service
