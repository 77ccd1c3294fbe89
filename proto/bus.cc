#include "proto/bus.h"

#include <algorithm>
#include <deque>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "common/error.h"
#include "common/file_io.h"
#include "proto/topics.h"

namespace smnet::proto {
namespace {

std::string DdsError(const std::string& what, dds_return_t rc) {
  std::string text = what + ": Cyclone DDS returned \"" + dds_strretcode(rc) + "\"";
  if (rc == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) {
    text += " (this participant's DDS Security permissions do not grant it: deploy/README.md, \"Security\")";
  }
  return text;
}

// A domain this process created from a configuration file, shared by the Buses on it.
struct SharedDomain {
  dds_entity_t handle = 0;
  std::string config_file;
  int users = 0;
};

std::mutex& DomainsMutex() {
  static std::mutex mutex;
  return mutex;
}

// Keyed by domain id; an entry lives while a Bus uses it.
std::map<int, SharedDomain>& Domains() {
  static std::map<int, SharedDomain> domains;
  return domains;
}

std::string Describe(const BusOptions& options) {
  return "DDS domain " + std::to_string(options.domain_id) + " with " +
         (options.config_file.empty() ? std::string("Cyclone's default configuration")
                                      : "configuration file '" + options.config_file + "'");
}

// Creates the domain of `options` from its configuration file, or joins the one this process already
// runs from the same file; a domain running another configuration is an error.
void AcquireDomain(const BusOptions& options) {
  std::lock_guard<std::mutex> lock(DomainsMutex());
  auto found = Domains().find(options.domain_id);
  if (found != Domains().end()) {
    if (found->second.config_file != options.config_file) {
      throw Error("cannot start " + Describe(options) + ": this process already runs the domain with '" +
                  found->second.config_file + "'");
    }
    ++found->second.users;
    return;
  }
  if (options.config_file.empty()) return;
  std::string xml;
  try {
    xml = ReadFileToString(options.config_file);
  } catch (const InputError& e) {
    throw InputError("cannot start " + Describe(options) + ": " + e.what());
  }
  const dds_entity_t domain = dds_create_domain(static_cast<dds_domainid_t>(options.domain_id), xml.c_str());
  if (domain == DDS_RETCODE_PRECONDITION_NOT_MET) {
    throw Error("cannot start " + Describe(options) +
                ": this process already runs the domain with Cyclone's default configuration");
  }
  if (domain < 0) {
    throw Error(DdsError("cannot start " + Describe(options), domain) + " (its log on stderr says why)");
  }
  Domains()[options.domain_id] = SharedDomain{domain, options.config_file, 1};
}

void ReleaseDomain(int domain_id) {
  std::lock_guard<std::mutex> lock(DomainsMutex());
  auto found = Domains().find(domain_id);
  if (found == Domains().end() || --found->second.users > 0) return;
  dds_delete(found->second.handle);
  Domains().erase(found);
}

// Polls `count_now` every few milliseconds until it reaches `count` or `timeout` passes.
template <typename CountFn>
bool WaitForCount(CountFn count_now, int count, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (count_now() < count) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// The topic entity of M on `participant`, with M's QoS.
template <typename M>
dds_entity_t CreateTopic(dds_entity_t participant, const dds_qos_t* qos) {
  const dds_entity_t topic = dds_create_topic(participant, Topic<M>::kDescriptor, Topic<M>::kName, qos, nullptr);
  if (topic < 0) throw Error(DdsError(std::string("cannot create DDS topic ") + Topic<M>::kName, topic));
  return topic;
}

// A QoS holding only `partitions`, for the publisher or subscriber of one writer or reader.
QosPtr PartitionQos(const Partitions& partitions) {
  QosPtr qos(dds_create_qos());
  if (partitions.empty()) return qos;
  std::vector<const char*> names;
  for (const std::string& name : partitions) names.push_back(name.c_str());
  dds_qset_partition(qos.get(), static_cast<uint32_t>(names.size()), names.data());
  return qos;
}

// "smnet/TourChunk in [env.a]", for errors.
template <typename M>
std::string Endpoint(const Partitions& partitions) {
  return std::string(Topic<M>::kName) + " in " + DescribePartitions(partitions);
}

// The partitions of the writer a sample came from, as discovery knows it; empty when it is gone.
Partitions WriterPartitions(dds_entity_t reader, dds_instance_handle_t publication) {
  dds_builtintopic_endpoint_t* endpoint = dds_get_matched_publication_data(reader, publication);
  if (endpoint == nullptr) return {};
  Partitions partitions;
  uint32_t n = 0;
  char** names = nullptr;
  if (endpoint->qos != nullptr && dds_qget_partition(endpoint->qos, &n, &names)) {
    for (uint32_t i = 0; i < n; ++i) {
      partitions.emplace_back(names[i]);
      dds_free(names[i]);
    }
    dds_free(names);
  }
  dds_builtintopic_free_endpoint(endpoint);  // It frees the struct too.
  return partitions;
}

// The partitions of the writers each reader heard from, by reader and publication handle, for
// Reader::TakeReceived. They are noted as each writer's data arrives, so that samples still held from a
// writer that has left keep theirs; each reader keeps its kMaxNotedWriters most recent. Cyclone's listener
// thread writes them, and hands memory over through atomics ThreadSanitizer cannot see, so they live in
// function-local statics (whose initialisation guard it does see) under one mutex, not in each Reader.
constexpr size_t kMaxNotedWriters = 4096;
struct NotedWriters {
  std::map<dds_instance_handle_t, Partitions> partitions;
  std::deque<dds_instance_handle_t> order;  // Oldest first.
};
std::mutex& NotedMutex() {
  static std::mutex mutex;
  return mutex;
}
std::map<dds_entity_t, NotedWriters>& Noted() {
  static std::map<dds_entity_t, NotedWriters> noted;
  return noted;
}

// Notes `partitions` of `publication` for `reader`; empty ones are not (a writer not described yet, or one
// in the default partition, is looked up at each sample).
void NoteWriter(dds_entity_t reader, dds_instance_handle_t publication, Partitions partitions) {
  if (partitions.empty()) return;
  std::lock_guard<std::mutex> guard(NotedMutex());
  NotedWriters& noted = Noted()[reader];
  if (!noted.partitions.emplace(publication, std::move(partitions)).second) return;
  noted.order.push_back(publication);
  if (noted.order.size() > kMaxNotedWriters) {
    noted.partitions.erase(noted.order.front());
    noted.order.pop_front();
  }
}

bool IsNoted(dds_entity_t reader, dds_instance_handle_t publication, Partitions* partitions = nullptr) {
  std::lock_guard<std::mutex> guard(NotedMutex());
  const auto noted = Noted().find(reader);
  if (noted == Noted().end()) return false;
  const auto found = noted->second.partitions.find(publication);
  if (found == noted->second.partitions.end()) return false;
  if (partitions != nullptr) *partitions = found->second;
  return true;
}

void ForgetReader(dds_entity_t reader) {
  std::lock_guard<std::mutex> guard(NotedMutex());
  Noted().erase(reader);
}

// The partitions of the writer of a sample `reader` took: noted, or looked up (and noted) now.
Partitions PartitionsOf(dds_entity_t reader, dds_instance_handle_t publication) {
  Partitions partitions;
  if (IsNoted(reader, publication, &partitions)) return partitions;
  partitions = WriterPartitions(reader, publication);
  NoteWriter(reader, publication, partitions);
  return partitions;
}

// The data-available listener of readers in partitions: notes every matched writer not noted yet. Data
// arriving means its writer is matched; at the match itself Cyclone 0.10 cannot describe a remote writer.
void OnDataAvailable(dds_entity_t reader, void*) {
  std::vector<dds_instance_handle_t> handles(16);
  dds_return_t n = dds_get_matched_publications(reader, handles.data(), handles.size());
  if (n > static_cast<dds_return_t>(handles.size())) {
    handles.resize(static_cast<size_t>(n) + 16);
    n = dds_get_matched_publications(reader, handles.data(), handles.size());
  }
  for (dds_return_t i = 0; i < std::min<dds_return_t>(n, static_cast<dds_return_t>(handles.size())); ++i) {
    if (!IsNoted(reader, handles[i])) NoteWriter(reader, handles[i], WriterPartitions(reader, handles[i]));
  }
}

}  // namespace

void BusOptions::Check() const {
  CheckOptionRange("BusOptions", "domain_id", domain_id, 0, 229);
  CheckOptionRange("BusOptions", "max_blocking_s", max_blocking_s, 0.001, 3600.0);
}

void ReadOptions(const OptionsNode& node, BusOptions* options) {
  node.Get("domain_id", &options->domain_id);
  node.Get("config_file", &options->config_file);
  node.Get("max_blocking_s", &options->max_blocking_s);
}

struct Bus::Impl {
  BusOptions options;
  bool domain_acquired = false;
  dds_entity_t participant = 0;

  ~Impl() {
    if (participant > 0) dds_delete(participant);
    if (domain_acquired) ReleaseDomain(options.domain_id);
  }
};

Bus::Bus(const BusOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  AcquireDomain(options);
  impl_->domain_acquired = true;
  impl_->participant = dds_create_participant(static_cast<dds_domainid_t>(options.domain_id), nullptr, nullptr);
  if (impl_->participant < 0) {
    throw Error(DdsError("cannot create a participant on " + Describe(options), impl_->participant));
  }
}

Bus::~Bus() = default;

const BusOptions& Bus::options() const { return impl_->options; }

// Entities are deleted children first; a handle of 0 was never created.
template <typename M>
struct Writer<M>::Impl {
  double max_blocking_s = 0.0;
  dds_entity_t topic = 0;
  dds_entity_t publisher = 0;
  dds_entity_t writer = 0;

  ~Impl() {
    if (writer > 0) dds_delete(writer);
    if (publisher > 0) dds_delete(publisher);
    if (topic > 0) dds_delete(topic);
  }
};

template <typename M>
Writer<M>::Writer(Bus& bus, const Partitions& partitions) : impl_(std::make_unique<Impl>()) {
  impl_->max_blocking_s = bus.options().max_blocking_s;
  const std::string what = "cannot create a DDS writer on " + Endpoint<M>(partitions);
  const QosPtr qos = MakeQos(Topic<M>::kQos, bus.options().max_blocking_s);
  impl_->topic = CreateTopic<M>(bus.impl().participant, qos.get());
  impl_->publisher = dds_create_publisher(bus.impl().participant, PartitionQos(partitions).get(), nullptr);
  if (impl_->publisher < 0) throw Error(DdsError(what, impl_->publisher));
  impl_->writer = dds_create_writer(impl_->publisher, impl_->topic, qos.get(), nullptr);
  if (impl_->writer < 0) throw Error(DdsError(what, impl_->writer));
}

template <typename M>
Writer<M>::~Writer() = default;

template <typename M>
void Writer<M>::Write(const M& message) {
  typename Topic<M>::Sample sample{};
  WriteScratch scratch;
  ToC(message, &sample, &scratch);
  const dds_return_t rc = dds_write(impl_->writer, &sample);
  if (rc == DDS_RETCODE_TIMEOUT) {
    std::ostringstream text;
    text << DdsError(std::string("cannot write to ") + Topic<M>::kName, rc)
         << ": its readers did not make room within BusOptions.max_blocking_s = " << impl_->max_blocking_s << " s";
    throw Error(text.str());
  }
  if (rc < 0) throw Error(DdsError(std::string("cannot write to ") + Topic<M>::kName, rc));
}

template <typename M>
int Writer<M>::MatchedReaders() const {
  dds_publication_matched_status_t status;
  const dds_return_t rc = dds_get_publication_matched_status(impl_->writer, &status);
  if (rc < 0) throw Error(DdsError(std::string("cannot get the readers of ") + Topic<M>::kName, rc));
  return static_cast<int>(status.current_count);
}

template <typename M>
bool Writer<M>::WaitForReaders(int count, std::chrono::milliseconds timeout) const {
  return WaitForCount([this] { return MatchedReaders(); }, count, timeout);
}

template <typename M>
struct Reader<M>::Impl {
  dds_entity_t topic = 0;
  dds_entity_t subscriber = 0;
  dds_entity_t reader = 0;
  dds_entity_t waitset = 0;
  // Deleting the reader also deletes its read condition, and its listener then runs no more.
  ~Impl() {
    if (waitset > 0) dds_delete(waitset);
    if (reader > 0) {
      dds_delete(reader);
      ForgetReader(reader);
    }
    if (subscriber > 0) dds_delete(subscriber);
    if (topic > 0) dds_delete(topic);
  }

  // Takes like Reader::Take and hands each valid sample and its info to `consume`.
  template <typename Consume>
  void TakeInto(std::chrono::milliseconds timeout, size_t max_samples, Consume consume);
};

template <typename M>
Reader<M>::Reader(Bus& bus, const Partitions& partitions) : impl_(std::make_unique<Impl>()) {
  const dds_entity_t participant = bus.impl().participant;
  const QosPtr qos = MakeQos(Topic<M>::kQos, bus.options().max_blocking_s);
  impl_->topic = CreateTopic<M>(participant, qos.get());
  const std::string what = "cannot create a DDS reader on " + Endpoint<M>(partitions);
  impl_->subscriber = dds_create_subscriber(participant, PartitionQos(partitions).get(), nullptr);
  if (impl_->subscriber < 0) throw Error(DdsError(what, impl_->subscriber));
  // The listener notes the writers' partitions as their data arrives (Cyclone copies the listener); a
  // reader in the default partition hears only writers in it, whose partitions are empty.
  dds_listener_t* listener = nullptr;
  if (!partitions.empty()) {
    listener = dds_create_listener(nullptr);
    dds_lset_data_available(listener, &OnDataAvailable);
  }
  impl_->reader = dds_create_reader(impl_->subscriber, impl_->topic, qos.get(), listener);
  if (listener != nullptr) dds_delete_listener(listener);
  if (impl_->reader < 0) throw Error(DdsError(what, impl_->reader));
  const dds_entity_t condition = dds_create_readcondition(impl_->reader, DDS_ANY_STATE);
  if (condition < 0) throw Error(DdsError(what, condition));
  impl_->waitset = dds_create_waitset(participant);
  if (impl_->waitset < 0) throw Error(DdsError(what, impl_->waitset));
  const dds_return_t rc = dds_waitset_attach(impl_->waitset, condition, 0);
  if (rc < 0) throw Error(DdsError(what, rc));
}

template <typename M>
Reader<M>::~Reader() = default;

template <typename M>
template <typename Consume>
void Reader<M>::Impl::TakeInto(std::chrono::milliseconds timeout, size_t max_samples, Consume consume) {
  SMNET_CHECK_MSG(max_samples > 0, "Reader::Take needs max_samples > 0");
  using Sample = typename Topic<M>::Sample;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::vector<void*> samples(max_samples);
  std::vector<dds_sample_info_t> infos(max_samples);
  while (true) {
    // A null first pointer asks Cyclone to lend its own sample memory, returned below.
    std::fill(samples.begin(), samples.end(), nullptr);
    const dds_return_t n = dds_take(reader, samples.data(), infos.data(), max_samples,
                                    static_cast<uint32_t>(max_samples));
    if (n < 0) throw Error(DdsError(std::string("cannot take from ") + Topic<M>::kName, n));
    struct Loan {
      dds_entity_t reader;
      void** samples;
      dds_return_t n;
      ~Loan() {
        if (n > 0) dds_return_loan(reader, samples, n);
      }
    } loan{reader, samples.data(), n};
    // Samples without valid data carry only a key and a change of instance state (a dispose).
    bool got = false;
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      consume(*static_cast<const Sample*>(samples[i]), infos[i]);
      got = true;
    }
    if (got) return;
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::steady_clock::duration::zero()) return;
    const dds_return_t rc = dds_waitset_wait(
        waitset, nullptr, 0, std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
    if (rc < 0) throw Error(DdsError(std::string("cannot wait for ") + Topic<M>::kName, rc));
  }
}

template <typename M>
std::vector<M> Reader<M>::Take(std::chrono::milliseconds timeout, size_t max_samples) {
  std::vector<M> messages;
  impl_->TakeInto(timeout, max_samples, [&](const typename Topic<M>::Sample& sample, const dds_sample_info_t&) {
    messages.push_back(FromC(sample));
  });
  return messages;
}

template <typename M>
std::vector<Received<M>> Reader<M>::TakeReceived(std::chrono::milliseconds timeout, size_t max_samples) {
  std::vector<Received<M>> messages;
  impl_->TakeInto(timeout, max_samples, [&](const typename Topic<M>::Sample& sample, const dds_sample_info_t& info) {
    messages.push_back({FromC(sample), PartitionsOf(impl_->reader, info.publication_handle)});
  });
  return messages;
}

template <typename M>
int Reader<M>::MatchedWriters() const {
  // Liveliness, not publication-matched: a writer whose lease lapsed (its process died) stops counting
  // after the lease, not after the participant lease of discovery.
  dds_liveliness_changed_status_t status;
  const dds_return_t rc = dds_get_liveliness_changed_status(impl_->reader, &status);
  if (rc < 0) throw Error(DdsError(std::string("cannot get the writers of ") + Topic<M>::kName, rc));
  return static_cast<int>(status.alive_count);
}

template <typename M>
bool Reader<M>::WaitForWriters(int count, std::chrono::milliseconds timeout) const {
  return WaitForCount([this] { return MatchedWriters(); }, count, timeout);
}

template class Writer<TourChunk>;
template class Writer<TourCommit>;
template class Writer<TourStatus>;
template class Writer<ChangeReport>;
template class Writer<ObjectQuery>;
template class Writer<ObjectQueryReply>;
template class Writer<ServerHealth>;
template class Reader<TourChunk>;
template class Reader<TourCommit>;
template class Reader<TourStatus>;
template class Reader<ChangeReport>;
template class Reader<ObjectQuery>;
template class Reader<ObjectQueryReply>;
template class Reader<ServerHealth>;

}  // namespace smnet::proto
