#pragma once
// Progress of a long loop: a bar on a terminal, a plain line every few seconds otherwise (logs, CI).
#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace handrig {

class Progress {
 public:
  Progress(std::string label, long total);
  ~Progress();
  void Tick(long n = 1);  // thread-safe

 private:
  void Report(long done, bool final);
  std::string label_;
  long total_;
  std::atomic<long> done_{0};
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_report_;
  bool tty_;
};

}  // namespace handrig
