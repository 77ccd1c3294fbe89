// The service's DDS sample handlers as a hostile client drives them: a sequence of chunks, commits and
// queries (names from a small pool, some invalid; payloads fuzzed, or valid frames; any index, count,
// checksum and upload id), then Tick and the workers, on the real Service and TourStore (data directory
// in /dev/shm) with stand-in stages that find one box per 200 points. Now and then the service is
// restarted on its data directory, so that Load reads what the previous inputs left. Whatever happens,
// the service must not crash, throw or hang, and its statuses must name valid tours.
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include "common/draco_codec.h"
#include "fuzz/fuzz_common.h"
#include "proto/tour_chunks.h"
#include "server/service/service.h"

namespace {

namespace fs = std::filesystem;
using namespace smnet;

class FewBoxesStages : public service::TourStages {
 public:
  std::vector<detect::Detection> Detect(const PointCloud& cloud, const std::function<void(double)>& progress) override {
    if (progress) progress(0.5);
    std::vector<detect::Detection> found;
    for (size_t i = 0; i + 200 <= cloud.size() && found.size() < 20; i += 200) {
      detect::Detection d;
      d.box.center = cloud.positions[i].cast<double>();
      d.box.size = Eigen::Vector3d(0.4, 0.4, 0.4);
      d.label = static_cast<int>(i / 200 % 2);
      d.score = 0.95;
      d.descriptor = {static_cast<float>(i % 7), 1.0f};
      found.push_back(d);
    }
    return found;
  }
  const std::vector<std::string>& class_names() const override { return names_; }
  match::MatchResult Match(const std::vector<detect::Detection>& a, const std::vector<detect::Detection>& b) const override {
    Eigen::MatrixXd scores = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(a.size()), static_cast<Eigen::Index>(b.size()));
    std::vector<std::pair<int, int>> pairs;
    for (size_t i = 0; i < a.size() && i < b.size(); ++i) pairs.emplace_back(static_cast<int>(i), static_cast<int>(i));
    return match::MakeMatchResult(scores, pairs);
  }

 private:
  std::vector<std::string> names_{"chair", "bed"};
};

class DiscardingOutbox : public service::Outbox {
 public:
  void Status(const proto::TourStatus& status) override {
    if (!IsValidName(status.environment) || !IsValidName(status.tour)) __builtin_trap();  // a status of no tour
  }
  void Report(const proto::ChangeReport&) override {}
};

// Reads the fuzz input front to back; past its end every value is zero.
class Input {
 public:
  Input(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool done() const { return at_ >= size_; }
  uint8_t Byte() { return at_ < size_ ? data_[at_++] : 0; }
  uint32_t U32() {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(Byte()) << (8 * i);
    return v;
  }
  std::vector<uint8_t> Bytes(size_t n) {
    n = std::min(n, size_ - std::min(size_, at_));
    std::vector<uint8_t> out(data_ + at_, data_ + at_ + n);
    at_ += n;
    return out;
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t at_ = 0;
};

struct State;
State& GetState();

const char* const kNames[] = {"home", "lab", "a", "b", "../x", "", "t.1", "a-b_c"};

struct State {
  fs::path dir;
  service::ServiceOptions options;
  DiscardingOutbox outbox;
  std::unique_ptr<service::Service> service;
  std::vector<proto::EncodedTour> valid;  // well-formed uploads to draw chunks and commits from
  int inputs_since_start = 0;

  State() {
    dir = fs::path(fs::exists("/dev/shm") ? "/dev/shm" : fs::temp_directory_path()) /
          ("smnet-service-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    // The service's store is removed when libFuzzer exits, so that repeated runs do not fill /dev/shm.
    std::atexit([] {
      State& state = GetState();
      state.service.reset();
      std::error_code ignored;
      fs::remove_all(state.dir, ignored);
    });
    options.data_dir = dir.string();
    options.detector_model = "stand-in";
    options.matcher = "stand-in";
    options.status_period_s = 0.0;
    options.queue_capacity = 4;
    options.limits.max_environments = 4;
    options.limits.max_tours_per_environment = 6;
    options.limits.max_chunks_per_tour = 8;
    options.limits.max_tour_points = 20000;
    options.limits.max_chunk_bytes = 1 << 16;
    options.limits.commit_timeout_s = 0.05;
    options.limits.upload_idle_s = 0.05;
    options.limits.max_detection_s = 2.0;
    // Small enough that inputs reach them: abandoned uploads expire, and the disk budgets refuse chunks.
    options.limits.abandoned_upload_s = 0.05;
    options.limits.max_environment_bytes = 96 << 10;
    options.limits.max_stored_bytes = 256 << 10;
    options.limits.min_free_bytes = 0;
    options.decode.max_points = 20000;
    for (int k = 0; k < 3; ++k) {
      PointCloud cloud;
      for (int i = 0; i < 600 * (k + 1); ++i) {
        cloud.Add(Eigen::Vector3f(0.01f * (i % 300), 0.02f * (i % 97), 0.005f * (i % 53)),
                  Rgb(static_cast<uint8_t>(i), static_cast<uint8_t>(k * 40), 7));
      }
      proto::ChunkingOptions chunking;
      chunking.max_points_per_chunk = 500;
      valid.push_back(proto::EncodeTour("home", "a", cloud, chunking));
    }
    Start();
  }
  void Start() {
    inputs_since_start = 0;
    service.reset();
    service = std::make_unique<service::Service>(options, [] { return std::make_unique<FewBoxesStages>(); }, &outbox);
  }
};

State& GetState() {
  static State* state = new State();
  return *state;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  State& s = GetState();
  ++s.inputs_since_start;
  Input in(data, size);
  for (int op = 0; op < 24 && !in.done(); ++op) {
    const uint8_t kind = in.Byte();
    const std::string env = kNames[in.Byte() % 8];
    const std::string tour = kNames[in.Byte() % 8];
    const proto::EncodedTour& valid = s.valid[in.Byte() % s.valid.size()];
    switch (kind % 6) {
      case 0:
      case 1: {  // a chunk: a valid one renamed, or fuzzed bytes with or without a right CRC
        proto::TourChunk chunk = valid.chunks[in.Byte() % valid.chunks.size()];
        chunk.environment = env;
        chunk.tour = tour;
        const uint8_t how = in.Byte();
        if (how & 1) chunk.payload = in.Bytes(in.Byte() * 4u);
        if (how & 2) chunk.index = in.Byte() % 12;
        chunk.crc32 = (how & 4) ? in.U32() : Crc32(chunk.payload.data(), chunk.payload.size());
        if (how & 8) chunk.upload = in.Byte();
        s.service->OnChunk(chunk);
        break;
      }
      case 2: {  // a commit: valid, or with fuzzed counts and checksum
        proto::TourCommit commit = valid.commit;
        commit.environment = env;
        commit.tour = tour;
        const uint8_t how = in.Byte();
        if (how & 1) commit.chunk_count = in.Byte() % 12;
        if (how & 2) commit.point_count = in.U32();
        if (how & 4) commit.checksum = in.U32();
        if (how & 8) commit.upload = in.Byte();
        if (how & 16) {  // camera poses: a real camera or a fuzzed one, poses of any rotation and position
          commit.views.camera = (how & 32) ? PinholeCamera{static_cast<int>(in.Byte()), 240, in.Byte() - 8.0, 160.0,
                                                           159.5, 119.5}
                                           : PinholeCamera{320, 240, 160.0, 160.0, 159.5, 119.5};
          for (int k = in.Byte() % 8; k > 0; --k) {
            Rigid3d pose;
            pose.rotation = Eigen::Quaterniond(in.Byte() / 128.0 - 1.0, in.Byte() / 128.0 - 1.0, 0.0, 0.0);
            if (how & 64) pose.rotation.normalize();
            pose.translation = Eigen::Vector3d(in.Byte() / 16.0, in.Byte() / 16.0, 1.5);
            commit.views.world_from_camera.push_back(pose);
          }
        }
        s.service->OnCommit(commit);
        break;
      }
      case 3: {  // a query of any kind
        proto::ObjectQuery query;
        query.client = "fuzz";
        query.environment = env;
        query.kind = static_cast<proto::QueryKind>(in.Byte() % 3);
        query.label = kNames[in.Byte() % 8];
        query.uid = in.Byte();
        query.since_tour = tour;
        s.service->OnQuery(query);
        break;
      }
      case 4:
        s.service->Tick();
        break;
      default:
        // A restart replays the whole data directory, by far the costliest step: an input asks for one with
        // the byte 1 (never the zeros past its end), and it happens at most once in 64 inputs, however many
        // of the corpus's inputs ask, so that Load does not take most of the run.
        if (in.Byte() == 1 && s.inputs_since_start >= 64) {
          if (!s.service->WaitIdle(std::chrono::milliseconds(10000))) __builtin_trap();  // a hang
          s.Start();  // restart on the data directory
        }
        break;
    }
  }
  s.service->Tick();
  s.service->Health();
  if (!s.service->WaitIdle(std::chrono::milliseconds(10000))) __builtin_trap();
  return 0;
}
