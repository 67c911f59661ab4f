#include "handrig/core/log.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <algorithm>

namespace handrig {

void InitLogging(bool verbose) {
  auto terminal = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  terminal->set_level(verbose ? spdlog::level::debug : spdlog::level::info);
  terminal->set_pattern("%^%l%$: %v");
  auto logger = std::make_shared<spdlog::logger>("handrig", terminal);
  logger->set_level(spdlog::level::debug);
  logger->flush_on(spdlog::level::debug);  // a killed run keeps its log lines
  spdlog::set_default_logger(logger);
}

ScopedLogFile::ScopedLogFile(const std::filesystem::path& path) {
  std::filesystem::create_directories(path.parent_path());
  sink_ = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path.string(), /*truncate=*/false);
  sink_->set_level(spdlog::level::debug);
  sink_->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  spdlog::default_logger()->sinks().push_back(sink_);
}

ScopedLogFile::~ScopedLogFile() {
  auto& sinks = spdlog::default_logger()->sinks();
  sink_->flush();
  sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
}

}  // namespace handrig
