#include "handrig/core/subprocess.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>

#include "handrig/core/error.h"
#include "handrig/core/log.h"

extern char** environ;

namespace handrig {

namespace {

std::string Quote(const std::string& arg) {
  if (arg.find_first_of(" \t'\"$\\") == std::string::npos && !arg.empty()) return arg;
  std::string out = "'";
  for (char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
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

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fd, STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fd, STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fd);
  if (rc != 0)
    throw Error("cannot start " + argv[0], std::strerror(rc),
                "is it installed? scripts/setup.sh installs everything handrig needs");

  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw Error("waiting for " + argv[0] + " failed", std::strerror(errno));
  }
  ProcessResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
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
