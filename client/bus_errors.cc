#include "client/bus_errors.h"

#include <sstream>

namespace smnet::client {

std::string DescribeBus(const proto::BusOptions& options) {
  return "DDS domain " + std::to_string(options.domain_id) + " (" +
         (options.config_file.empty() ? std::string("Cyclone's default configuration") : options.config_file) + ")";
}

Error NoServerError(const proto::BusOptions& options, double timeout_s) {
  return Error("no smnet server on " + DescribeBus(options) + " answered within " + FormatSeconds(timeout_s) +
               "; is smnet-server running with the same domain and Cyclone configuration?");
}

std::string FormatSeconds(double seconds) {
  std::ostringstream text;
  text << seconds << " s";
  return text.str();
}

}  // namespace smnet::client
