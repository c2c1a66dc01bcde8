#include "harrier/services/log.hpp"

#include <stdexcept>

namespace harrier::services {

void InitLogging(const std::string& process_name, const std::string& level) {
  const spdlog::level::level_enum lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off") {
    throw std::invalid_argument("InitLogging(): log level '" + level +
                                "' is not one of trace, debug, info, warn, error, off");
  }
  spdlog::set_pattern("[%H:%M:%S.%e] [" + process_name + "] [%^%l%$] %v");
  spdlog::set_level(lvl);
  spdlog::flush_on(spdlog::level::warn);
}

}  // namespace harrier::services
