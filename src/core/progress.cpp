#include "handrig/core/progress.h"

#include <unistd.h>

#include <cstdio>

#include "handrig/core/log.h"

namespace handrig {

Progress::Progress(std::string label, long total)
    : label_(std::move(label)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_report_(start_),
      tty_(isatty(STDERR_FILENO)) {}

Progress::~Progress() {
  if (total_ > 0) Report(done_.load(), true);
}

void Progress::Tick(long n) {
  const long done = done_ += n;
  const auto now = std::chrono::steady_clock::now();
  const auto interval = tty_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(5000);
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || now - last_report_ < interval) return;
  last_report_ = now;
  Report(done, false);
}

void Progress::Report(long done, bool final) {
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const int percent = total_ > 0 ? static_cast<int>(100 * done / total_) : 100;
  if (tty_) {
    const int width = 30, filled = width * percent / 100;
    std::fprintf(stderr, "\r%s [%s%s] %3d%% %ld/%ld %.0fs%s", label_.c_str(),
                 std::string(filled, '#').c_str(), std::string(width - filled, ' ').c_str(), percent,
                 done, total_, seconds, final ? "\n" : "");
    std::fflush(stderr);
    if (final) spdlog::debug("{}: {}/{} in {:.1f} s", label_, done, total_, seconds);
  } else {
    spdlog::info("{}: {}/{} ({}%) {:.0f} s", label_, done, total_, percent, seconds);
  }
}

}  // namespace handrig
