// Logging through spdlog: one stderr logger for the whole process, configured once at start.
#pragma once

#include <string>

#include <spdlog/spdlog.h>

namespace smnet {

// Sets the process log level from `level` ("trace", "debug", "info", "warn", "error", "off") and
// the timestamped pattern; throws OptionsError naming the allowed levels for anything else.
void InitLogging(const std::string& level);

}  // namespace smnet
