#include "handrig/core/subprocess.h"

#include <fcntl.h>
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

std::string LastNonEmptyLine(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t=-") != std::string::npos) last = line;
  return last;
}

// Waits for the child; while it runs, says every 10 s what its log last said, so a long COLMAP
// step is visibly alive on the terminal and in CI logs.
int WaitReportingProgress(pid_t pid, const std::vector<std::string>& argv,
                          const std::filesystem::path& log_file) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last_report = start;
  const std::string what = argv.size() > 1 ? argv[0] + " " + argv[1] : argv[0];
  for (;;) {
    int status = 0;
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) return status;
    if (done < 0 && errno != EINTR)
      throw Error("waiting for " + argv[0] + " failed", std::strerror(errno));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (Clock::now() - last_report < std::chrono::seconds(10)) continue;
    last_report = Clock::now();
    const auto seconds = std::chrono::duration_cast<std::chrono::seconds>(last_report - start);
    spdlog::info("  {} running for {} s: {}", what, seconds.count(), LastNonEmptyLine(log_file));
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
  const int fd = open(log_file.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw Error("cannot open log file " + log_file.string(), std::strerror(errno));

  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fd);
    throw Error("cannot start " + argv[0], std::strerror(errno));
  }
  if (pid == 0) {
    // The child dies with us: a killed run must not leave COLMAP writing into the workspace.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    const int null_fd = open("/dev/null", O_RDONLY);
    dup2(null_fd, STDIN_FILENO);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    execvp(args[0], args.data());
    const char message[] = "handrig: cannot execute the program\n";
    [[maybe_unused]] auto ignored = write(STDERR_FILENO, message, sizeof message - 1);
    _exit(127);
  }
  close(fd);

  const int status = WaitReportingProgress(pid, argv, log_file);
  ProcessResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  if (result.exit_code == 127 && !ProgramExists(argv[0]))
    throw Error("cannot start " + argv[0], "it is not installed or not on PATH",
                "scripts/setup.sh installs everything handrig needs");
  result.tail = LastLines(log_file, tail_lines);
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
