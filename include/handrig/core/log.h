#pragma once
// One logger for the whole program: spdlog's default logger. Library code logs with
// spdlog::info/debug/warn; the terminal shows info and above, a stage's log file gets everything.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <memory>

namespace handrig {

// Sets up the default logger with a terminal sink (colour when a tty). verbose: debug on terminal.
void InitLogging(bool verbose = false);

// While alive, everything logged also goes (at debug level) to `path`, appended.
class ScopedLogFile {
 public:
  explicit ScopedLogFile(const std::filesystem::path& path);
  ~ScopedLogFile();
  ScopedLogFile(const ScopedLogFile&) = delete;
  ScopedLogFile& operator=(const ScopedLogFile&) = delete;

 private:
  std::shared_ptr<spdlog::sinks::sink> sink_;
};

}  // namespace handrig
