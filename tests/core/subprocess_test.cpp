#include "handrig/core/subprocess.h"

#include <gtest/gtest.h>

#include "handrig/core/error.h"
#include "handrig/core/files.h"

namespace handrig {
namespace {

TEST(Subprocess, CapturesOutputAndExitCode) {
  const auto log = std::filesystem::temp_directory_path() / "handrig_subprocess_test.log";
  std::filesystem::remove(log);
  const ProcessResult ok = RunProcess({"sh", "-c", "echo hello; echo oops >&2"}, log);
  EXPECT_EQ(ok.exit_code, 0);
  EXPECT_EQ(ok.tail, "hello\noops\n");
  EXPECT_EQ(ReadFile(log), "$ sh -c 'echo hello; echo oops >&2'\nhello\noops\n");
  const ProcessResult progress = RunProcess({"sh", "-c", "printf '1/3\\r2/3\\r3/3'"}, log, 2);
  EXPECT_EQ(progress.tail, "2/3\n3/3\n");
  const ProcessResult bad = RunProcess({"sh", "-c", "exit 7"}, log);
  EXPECT_EQ(bad.exit_code, 7);
  EXPECT_THROW(RequireSuccess(bad, "sh", "", log), Error);
  EXPECT_NO_THROW(RequireSuccess(ok, "sh", "", log));
  const ProcessResult killed = RunProcess({"sh", "-c", "kill -9 $$"}, log);
  EXPECT_EQ(killed.exit_code, 128 + 9);
  EXPECT_THROW(RunProcess({"handrig-no-such-program"}, log), Error);
  std::filesystem::remove(log);
}

TEST(Subprocess, LastLinesKeepsTheEnd) {
  const auto file = std::filesystem::temp_directory_path() / "handrig_lastlines.txt";
  WriteFileAtomic(file, "1\n2\n3\n4\n");
  EXPECT_EQ(LastLines(file, 2), "3\n4\n");
  EXPECT_EQ(LastLines(file / "missing", 2), "");
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace handrig
