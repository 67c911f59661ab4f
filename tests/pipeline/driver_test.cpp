// The driver's cache rules (DESIGN.md §3) on a toy three-stage pipeline that writes small files.
#include "pipeline/driver.h"

#include <gtest/gtest.h>

#include <ctime>
#include <fstream>
#include <map>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/core/subprocess.h"
#include "pipeline/manifest.h"
#include "pipeline/stages.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

std::map<std::string, int> g_runs;
bool g_fail_matching = false;

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

StageTable ToyStages() {
  return StageTable({
      {"ingest",
       1,
       {},
       {"a.txt"},
       [](StageContext& ctx) {
         ++g_runs["ingest"];
         int photos = 0;
         for ([[maybe_unused]] const auto& e : fs::directory_iterator(ctx.photos_dir)) ++photos;
         WriteText(ctx.Out("a.txt"), std::to_string(photos));
         return StageResult{{{"photos", photos}}, "ok"};
       },
       /*reads_photos=*/true},
      {"features",
       1,
       {"ingest"},
       {"b/x.txt"},
       [](StageContext& ctx) {
         ++g_runs["features"];
         WriteText(ctx.Out("b/x.txt"), ReadFile(ctx.In("a.txt")) + "+features");
         return StageResult{};
       }},
      {"matching",
       1,
       {"features"},
       {"c.txt"},
       [](StageContext& ctx) {
         ++g_runs["matching"];
         WriteText(ctx.Out("c.txt"), "partial");
         if (g_fail_matching)
           throw Error("toy failure", "because the test said so", "fix the test");
         WriteText(ctx.Out("c.txt"), ReadFile(ctx.In("b/x.txt")) + "+matching");
         return StageResult{};
       }},
      {"sfm", 1, {"matching"}, {"d.txt"}, {}},  // not implemented
      {"undistort",
       1,
       {"sfm"},
       {"e.txt"},  // needs a stage that is not implemented
       [](StageContext& ctx) {
         ++g_runs["undistort"];
         WriteText(ctx.Out("e.txt"), "e");
         return StageResult{};
       }},
      {"keypoints2d",
       1,
       {"features"},
       {"f.txt"},  // independent of it: runs
       [](StageContext& ctx) {
         ++g_runs["keypoints2d"];
         WriteText(ctx.Out("f.txt"), "f");
         return StageResult{};
       }},
  });
}

class DriverTest : public ::testing::Test {
 protected:
  void SetUp() override {
    InitLogging();
    root_ = fs::temp_directory_path() / ("handrig_driver_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "photos");
    WriteText(root_ / "photos" / "1.jpg", "x");
    WriteText(root_ / "photos" / "2.jpg", "y");
    options_.workspace = root_ / "ws";
    options_.photos_dir = root_ / "photos";
    g_runs.clear();
    g_fail_matching = false;
  }
  void TearDown() override { fs::remove_all(root_); }

  int Run(DriverOptions options) { return RunPipeline(stages_, options); }
  Manifest LoadManifest() { return Manifest::Load(options_.workspace); }

  StageTable stages_ = ToyStages();
  fs::path root_;
  DriverOptions options_;
};

TEST_F(DriverTest, RunsEveryImplementedStageOnceThenCachesThem) {
  EXPECT_EQ(Run(options_), 0);
  EXPECT_EQ(g_runs, (std::map<std::string, int>{
                        {"ingest", 1}, {"features", 1}, {"matching", 1}, {"keypoints2d", 1}}));
  EXPECT_EQ(ReadFile(options_.workspace / "c.txt"), "2+features+matching");
  EXPECT_FALSE(fs::exists(options_.workspace / "d.txt"));  // not implemented: nothing written
  EXPECT_FALSE(fs::exists(options_.workspace / "e.txt"));  // waits for it
  EXPECT_EQ(Run(options_), 0);
  EXPECT_EQ(g_runs["ingest"] + g_runs["features"] + g_runs["matching"], 3);
  const Manifest m = LoadManifest();
  EXPECT_EQ(m.Find("ingest")->status, StageStatus::kDone);
  EXPECT_EQ(m.Find("ingest")->summary["photos"], 2);
  EXPECT_EQ(m.Find("sfm"), nullptr);
  EXPECT_TRUE(fs::exists(options_.workspace / "config.yaml"));
  EXPECT_FALSE(fs::exists(options_.workspace / ".tmp" / "matching"));
}

TEST_F(DriverTest, ChangedOptionReRunsThatStageAndDownstreamOnly) {
  ASSERT_EQ(Run(options_), 0);
  DriverOptions changed = options_;
  changed.assignments = {"features.max_num_features=5000"};
  EXPECT_EQ(Run(changed), 0);
  EXPECT_EQ(g_runs["ingest"], 1);
  EXPECT_EQ(g_runs["features"], 2);
  EXPECT_EQ(g_runs["matching"], 2);
  // The effective config persists in WS/config.yaml: the next plain run is cached.
  EXPECT_EQ(Run(options_), 0);
  EXPECT_EQ(g_runs["features"], 2);
}

TEST_F(DriverTest, NewPhotoReRunsIngest) {
  ASSERT_EQ(Run(options_), 0);
  WriteText(root_ / "photos" / "3.jpg", "z");
  EXPECT_EQ(Run(options_), 0);
  EXPECT_EQ(g_runs["ingest"], 2);
  EXPECT_EQ(ReadFile(options_.workspace / "a.txt"), "3");
}

TEST_F(DriverTest, FromForcesThatStageAndEverythingAfter) {
  ASSERT_EQ(Run(options_), 0);
  DriverOptions from = options_;
  from.from = "features";
  EXPECT_EQ(Run(from), 0);
  EXPECT_EQ(g_runs["ingest"], 1);
  EXPECT_EQ(g_runs["features"], 2);
  EXPECT_EQ(g_runs["matching"], 2);
}

TEST_F(DriverTest, ToStopsAfterThatStage) {
  DriverOptions to = options_;
  to.to = "features";
  EXPECT_EQ(Run(to), 0);
  EXPECT_EQ(g_runs["matching"], 0);
}

TEST_F(DriverTest, FailedStageKeepsPreviousOutputsAndIsRetried) {
  ASSERT_EQ(Run(options_), 0);
  g_fail_matching = true;
  DriverOptions from = options_;
  from.from = "matching";
  EXPECT_EQ(Run(from), 3);
  EXPECT_EQ(ReadFile(options_.workspace / "c.txt"), "2+features+matching");  // untouched
  EXPECT_EQ(LoadManifest().Find("matching")->status, StageStatus::kFailed);
  EXPECT_EQ(LoadManifest().Find("matching")->error, "toy failure");
  EXPECT_FALSE(fs::exists(options_.workspace / ".tmp" / "matching"));
  g_fail_matching = false;
  EXPECT_EQ(Run(options_), 0);
  EXPECT_EQ(g_runs["features"], 1);
  EXPECT_EQ(g_runs["matching"], 3);
}

TEST_F(DriverTest, InterruptedStageIsRedoneAlone) {
  ASSERT_EQ(Run(options_), 0);
  // What a kill -9 during features leaves: a "running" record and a half-written temp folder.
  Manifest m = LoadManifest();
  m.stages["features"].status = StageStatus::kRunning;
  m.Save(options_.workspace);
  WriteText(options_.workspace / ".tmp" / "features" / "b" / "x.txt", "half");
  EXPECT_EQ(Run(options_), 0);
  EXPECT_EQ(g_runs["ingest"], 1);
  EXPECT_EQ(g_runs["features"], 2);
  EXPECT_EQ(g_runs["matching"], 2);  // its input was re-run
  EXPECT_EQ(ReadFile(options_.workspace / "b/x.txt"), "2+features");
}

TEST_F(DriverTest, MissingOutputIsRebuilt) {
  ASSERT_EQ(Run(options_), 0);
  fs::remove(options_.workspace / "c.txt");
  EXPECT_EQ(Run(options_), 0);
  EXPECT_EQ(g_runs["matching"], 2);
  EXPECT_EQ(g_runs["features"], 1);
}

TEST_F(DriverTest, RunStageRefusesWhenAnInputIsStale) {
  ASSERT_EQ(Run(options_), 0);
  DriverOptions changed = options_;
  changed.assignments = {"ingest.max_image_size=900"};
  try {
    RunSingleStage(stages_, "matching", changed);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needs ingest"), std::string::npos) << e.what();
  }
  EXPECT_EQ(g_runs["matching"], 1);
  EXPECT_EQ(RunSingleStage(stages_, "matching", options_), 0);  // up-to-date inputs: runs
  EXPECT_EQ(g_runs["matching"], 2);
  EXPECT_EQ(g_runs["features"], 1);
}

TEST_F(DriverTest, UnknownStageAndBadOptionAreInputErrors) {
  DriverOptions bad = options_;
  bad.from = "nonsense";
  EXPECT_THROW(Run(bad), InputError);
  bad = options_;
  bad.assignments = {"features.max_num_features=lots"};
  EXPECT_THROW(Run(bad), InputError);
  bad.assignments = {"features.max_num_features=10"};  // fails Check()
  EXPECT_THROW(Run(bad), InputError);
  bad = options_;
  bad.photos_dir = root_ / "no_such_folder";
  EXPECT_THROW(Run(bad), InputError);
  EXPECT_FALSE(fs::exists(options_.workspace / "manifest.json"));
}

// The record's cpu_s counts the stage's own threads and the programs it runs; a stage on one
// thread cannot use more CPU than wall time.
TEST_F(DriverTest, RecordsTheCpuTimeOfTheStageAndOfItsPrograms) {
  const StageTable busy({
      {"ingest",
       1,
       {},
       {"a.txt"},
       [](StageContext& ctx) {
         const std::clock_t start = std::clock();
         volatile double x = 0;
         while (std::clock() - start < CLOCKS_PER_SEC / 4) x = x + 1;
         WriteText(ctx.Out("a.txt"), "a");
         return StageResult{};
       },
       /*reads_photos=*/true},
      {"features",
       1,
       {"ingest"},
       {"b.txt"},
       [](StageContext& ctx) {
         const ProcessResult r = RunProcess(
             {"awk", "BEGIN { for (i = 0; i < 2e7; i++) s += i; print s }"}, ctx.log_file);
         RequireSuccess(r, "awk", "", ctx.log_file);
         WriteText(ctx.Out("b.txt"), "b");
         return StageResult{};
       }},
  });
  ASSERT_EQ(RunPipeline(busy, options_), 0);
  const Manifest m = LoadManifest();
  const StageRecord& own = *m.Find("ingest");
  EXPECT_GE(own.cpu_s, 0.25);
  EXPECT_LE(own.cpu_s, own.duration_s + 0.05);
  EXPECT_GE(m.Find("features")->cpu_s, 0.1);  // awk's loop, about a second
}

}  // namespace
}  // namespace handrig
