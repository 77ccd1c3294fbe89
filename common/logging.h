// Logging through spdlog: one stderr logger for the whole process, configured once at start.
#pragma once

#include <functional>
#include <string>

#include <spdlog/spdlog.h>

namespace smnet {

// Sets the process log level from `level` ("trace", "debug", "info", "warn", "error", "off") and
// the timestamped pattern; throws OptionsError naming the allowed levels for anything else.
void InitLogging(const std::string& level);

// The body of a command-line tool: sets the log level, runs `body` and returns its exit code. An
// smnet::Error (bad input, options or IO) is logged as "<tool>: <message>" and gives 2, any other exception
// 3, so that scripts can tell a user's mistake from a bug.
int RunTool(const char* tool, const std::string& log_level, const std::function<int()>& body);

}  // namespace smnet
