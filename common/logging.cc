#include "common/logging.h"

#include <spdlog/sinks/stdout_color_sinks.h>

#include "common/error.h"

namespace smnet {

void InitLogging(const std::string& level) {
  const spdlog::level::level_enum parsed = spdlog::level::from_str(level);
  // from_str maps unknown names to "off", so only the word "off" itself may mean off.
  if (parsed == spdlog::level::off && level != "off") {
    throw OptionsError("log level '" + level + "': must be one of trace, debug, info, warn, error, off");
  }
  auto logger = spdlog::stderr_color_mt("smnet");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%Y-%m-%d %H:%M:%S.%e %^%-5l%$ %v");
  spdlog::set_level(parsed);
}

int RunTool(const char* tool, const std::string& log_level, const std::function<int()>& body) {
  try {
    InitLogging(log_level);
    return body();
  } catch (const Error& e) {
    spdlog::error("{}: {}", tool, e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}: unexpected error: {}", tool, e.what());
    return 3;
  }
}

}  // namespace smnet
