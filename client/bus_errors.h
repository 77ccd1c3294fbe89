// The words every client uses to say which bus it is on and that no server answered on it, so that each
// command's "no server" message names the domain, the configuration file and the time it waited.
#pragma once

#include <string>

#include "common/error.h"
#include "proto/bus.h"

namespace smnet::client {

// "DDS domain 0 (configs/cyclonedds.xml)", or "(Cyclone's default configuration)" without a file.
std::string DescribeBus(const proto::BusOptions& options);

// "no smnet server on DDS domain 0 (configs/cyclonedds.xml) answered within 10 s; is smnet-server running
// with the same domain and Cyclone configuration?"
Error NoServerError(const proto::BusOptions& options, double timeout_s);

// `seconds` as "10 s" or "0.5 s", for messages.
std::string FormatSeconds(double seconds);

}  // namespace smnet::client
