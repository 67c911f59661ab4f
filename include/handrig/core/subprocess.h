#pragma once
// Running external programs (COLMAP). The command line and all of the program's output are
// appended to a log file; the caller gets the exit status and the last lines for error messages.
#include <filesystem>
#include <string>
#include <vector>

namespace handrig {

struct ProcessResult {
  int exit_code = -1;    // the program's exit status, or 128+signal when killed by a signal
  std::string tail;      // last lines of its output
};

// Runs argv[0] (looked up on PATH) with stdout and stderr appended to `log_file`. Blocks until
// it exits. Throws Error when the program cannot be started.
ProcessResult RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log_file,
                         int tail_lines = 15);

// Throws Error("<what> failed", exit code + output tail, hint) unless the result is success.
void RequireSuccess(const ProcessResult& result, const std::string& what, const std::string& hint,
                    const std::filesystem::path& log_file);

// The last `n` lines of a text file ("" when missing).
std::string LastLines(const std::filesystem::path& file, int n);

// True when `program` is found on PATH.
bool ProgramExists(const std::string& program);

}  // namespace handrig
