#include "services/logging.hpp"

#include <mutex>
#include <stdexcept>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace rigloop::services {
namespace {

std::mutex& LevelMutex() {
  static std::mutex mutex;
  return mutex;
}

spdlog::level::level_enum& CurrentLevel() {
  static spdlog::level::level_enum level = spdlog::level::info;
  return level;
}

}  // namespace

void SetLogLevel(const std::string& level) {
  static const char* const kNames[] = {"trace", "debug", "info", "warn", "error", "off"};
  static const spdlog::level::level_enum kLevels[] = {
      spdlog::level::trace, spdlog::level::debug, spdlog::level::info,
      spdlog::level::warn,  spdlog::level::err,   spdlog::level::off};
  for (int i = 0; i < 6; ++i) {
    if (level == kNames[i]) {
      std::lock_guard<std::mutex> lock(LevelMutex());
      CurrentLevel() = kLevels[i];
      spdlog::set_level(kLevels[i]);
      return;
    }
  }
  throw std::invalid_argument("unknown log level '" + level +
                              "' (expected trace, debug, info, warn, error or off)");
}

std::shared_ptr<spdlog::logger> Logger(const std::string& name) {
  std::lock_guard<std::mutex> lock(LevelMutex());
  if (auto existing = spdlog::get(name)) return existing;
  auto logger = spdlog::stderr_color_mt(name);
  logger->set_pattern("%H:%M:%S.%e %^%-5l%$ [%n] %v");
  logger->set_level(CurrentLevel());
  return logger;
}

}  // namespace rigloop::services
