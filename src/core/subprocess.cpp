#include "handrig/core/subprocess.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <thread>
#include <csignal>
#include <cstring>
#include <deque>
#include <fstream>

#include "handrig/core/error.h"
#include "handrig/core/log.h"

namespace handrig {

namespace {

std::string Quote(const std::string& arg) {
  if (arg.find_first_of(" \t'\"$\\") == std::string::npos && !arg.empty()) return arg;
  std::string out = "'";
  for (char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The child's output, as it arrives: appended to the log, last lines kept for messages.
class OutputCollector {
 public:
  OutputCollector(int log_fd, int tail_lines) : log_fd_(log_fd), tail_lines_(tail_lines) {}

  void Add(const char* data, size_t size) {
    [[maybe_unused]] const ssize_t written = write(log_fd_, data, size);
    for (size_t i = 0; i < size; ++i) {
      // COLMAP redraws progress with '\r'; treat it as a line end.
      if (data[i] != '\n' && data[i] != '\r') {
        partial_ += data[i];
        continue;
      }
      if (partial_.find_first_not_of(" \t=-") != std::string::npos) {
        lines_.push_back(partial_);
        if (static_cast<int>(lines_.size()) > tail_lines_) lines_.pop_front();
      }
      partial_.clear();
    }
  }
  std::string last_line() const { return lines_.empty() ? partial_ : lines_.back(); }
  std::string tail() const {
    std::deque<std::string> lines = lines_;
    if (!partial_.empty()) lines.push_back(partial_);
    if (static_cast<int>(lines.size()) > tail_lines_) lines.pop_front();
    std::string out;
    for (const auto& l : lines) out += l + "\n";
    return out;
  }

 private:
  int log_fd_;
  int tail_lines_;
  std::deque<std::string> lines_;
  std::string partial_;
};

// Reads the child's output until it closes it; every 10 s says what the child last printed, so
// a long COLMAP step is visibly alive on the terminal and in CI logs.
void CollectOutput(int pipe_fd, const std::string& what, OutputCollector* output) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last_report = start;
  char buffer[1 << 14];
  for (;;) {
    pollfd p{pipe_fd, POLLIN, 0};
    const int ready = poll(&p, 1, 1000);
    if (ready < 0 && errno != EINTR) break;
    if (ready > 0) {
      const ssize_t n = read(pipe_fd, buffer, sizeof buffer);
      if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) break;
      if (n > 0) output->Add(buffer, static_cast<size_t>(n));
    }
    if (Clock::now() - last_report < std::chrono::seconds(10)) continue;
    last_report = Clock::now();
    const auto seconds = std::chrono::duration_cast<std::chrono::seconds>(last_report - start);
    spdlog::info("  {} running for {} s: {}", what, seconds.count(), output->last_line());
  }
}

}  // namespace

std::string LastLines(const std::filesystem::path& file, int n) {
  std::ifstream in(file);
  std::deque<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    lines.push_back(line);
    if (static_cast<int>(lines.size()) > n) lines.pop_front();
  }
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

bool ProgramExists(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::string p(path);
  size_t start = 0;
  while (start <= p.size()) {
    size_t end = p.find(':', start);
    if (end == std::string::npos) end = p.size();
    const auto candidate = std::filesystem::path(p.substr(start, end - start)) / program;
    if (access(candidate.c_str(), X_OK) == 0) return true;
    start = end + 1;
  }
  return false;
}

ProcessResult RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log_file,
                         int tail_lines) {
  HR_CHECK(!argv.empty());
  std::string command_line;
  for (const auto& a : argv) command_line += (command_line.empty() ? "" : " ") + Quote(a);
  spdlog::debug("running: {}", command_line);
  spdlog::default_logger()->flush();
  std::filesystem::create_directories(log_file.parent_path());
  {
    std::ofstream log(log_file, std::ios::app);
    log << "$ " << command_line << "\n";
  }
  const int log_fd = open(log_file.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (log_fd < 0) throw Error("cannot open log file " + log_file.string(), std::strerror(errno));
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) {
    close(log_fd);
    throw Error("cannot start " + argv[0], std::strerror(errno));
  }

  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid == 0) {
    // The child dies with us: a killed run must not leave COLMAP writing into the workspace.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    const int null_fd = open("/dev/null", O_RDONLY);
    dup2(null_fd, STDIN_FILENO);
    dup2(pipe_fds[1], STDOUT_FILENO);
    dup2(pipe_fds[1], STDERR_FILENO);
    execvp(args[0], args.data());
    const char message[] = "handrig: cannot execute the program\n";
    [[maybe_unused]] auto ignored = write(STDERR_FILENO, message, sizeof message - 1);
    _exit(127);
  }
  close(pipe_fds[1]);
  if (pid < 0) {
    close(pipe_fds[0]);
    close(log_fd);
    throw Error("cannot start " + argv[0], std::strerror(errno));
  }
  OutputCollector output(log_fd, tail_lines);
  CollectOutput(pipe_fds[0], argv.size() > 1 ? argv[0] + " " + argv[1] : argv[0], &output);
  close(pipe_fds[0]);
  close(log_fd);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw Error("waiting for " + argv[0] + " failed", std::strerror(errno));

  ProcessResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  if (result.exit_code == 127 && !ProgramExists(argv[0]))
    throw Error("cannot start " + argv[0], "it is not installed or not on PATH",
                "scripts/setup.sh installs everything handrig needs");
  result.tail = output.tail();
  spdlog::debug("{} exited with {}", argv[0], result.exit_code);
  return result;
}

void RequireSuccess(const ProcessResult& result, const std::string& what, const std::string& hint,
                    const std::filesystem::path& log_file) {
  if (result.exit_code == 0) return;
  throw Error(what + " failed (exit code " + std::to_string(result.exit_code) + ")",
              "last lines of " + log_file.string() + ":\n" + result.tail, hint);
}

}  // namespace handrig
