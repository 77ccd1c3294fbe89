// The service's state rebuilt from its data directory (tour_store.h), at every start and so after a
// kill -9: what the server accepted comes back, what it had not yet persisted never counted.
#pragma once

#include <string>

#include "common/draco_codec.h"
#include "server/service/environment_state.h"
#include "server/service/tour_store.h"

namespace smnet::service {

// Every environment of `store`, after deleting the leftovers of interrupted writes: failed tours keep
// their reasons; done tours are replayed in order (ReplayEnvironment); committed tours not done are queued
// again in their order, with their detections when those were stored; chunks of uncommitted tours are
// kept, their records re-read from the files (`decode` bounds the frame headers; a chunk that cannot be
// read is left out, with a warning, and its client sends it again).
Environments LoadEnvironments(TourStore* store, const DecodeLimits& decode);

// Rebuilds `env`'s identities and reference from its done tours' stored results, in order, and queues its
// committed tours that are not done; a done tour whose result cannot be read fails, naming why.
void ReplayEnvironment(const TourStore& store, const std::string& env_name, Environment* env);

}  // namespace smnet::service
