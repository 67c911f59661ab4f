#include "handrig/core/files.h"

#include <gtest/gtest.h>

#include "handrig/core/error.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

TEST(Files, AtomicWritesLeaveOnlyTheNewFileWhetherSyncedNowOrLater) {
  const fs::path dir = fs::temp_directory_path() / "handrig_files_test";
  fs::remove_all(dir);
  WriteFileAtomic(dir / "a.bin", "old");
  WriteFileAtomic(dir / "a.bin", {"new ", "parts"}, FileSync::kLater);
  WriteFileAtomic(dir / "b.bin", {"synced"}, FileSync::kNow);
  SyncFileSystem(dir);
  EXPECT_EQ(ReadFile(dir / "a.bin"), "new parts");
  EXPECT_EQ(ReadFile(dir / "b.bin"), "synced");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 2)
      << "a temp file was left behind";
  fs::remove_all(dir);
}

TEST(Files, SyncingAMissingFolderIsAnError) {
  EXPECT_THROW(SyncFileSystem(fs::temp_directory_path() / "handrig_no_such_folder"), Error);
}

}  // namespace
}  // namespace handrig
