#include <gtest/gtest.h>

#include <fstream>

#include "handrig/core/error.h"
#include "pipeline/config.h"

namespace handrig {
namespace {

TEST(Config, SetChangesOneFieldAndRejectsNonsense) {
  Config c;
  ApplyAssignment("features.max_num_features=16000", &c);
  EXPECT_EQ(c.features.max_num_features, 16000);
  ApplyAssignment("matching.method=sequential", &c);
  EXPECT_EQ(c.matching.method, MatchingMethod::kSequential);
  ApplyAssignment("sfm.init_min_tri_angle=4.5", &c);
  EXPECT_DOUBLE_EQ(c.sfm.init_min_tri_angle, 4.5);
  ApplyAssignment("matching.guided_matching=false", &c);
  EXPECT_FALSE(c.matching.guided_matching);
  EXPECT_THROW(ApplyAssignment("features.max_num_features=12k", &c), InputError);
  EXPECT_THROW(ApplyAssignment("matching.method=fancy", &c), InputError);
  EXPECT_THROW(ApplyAssignment("features.no_such_key=1", &c), InputError);
  EXPECT_THROW(ApplyAssignment("nosection.key=1", &c), InputError);
  EXPECT_THROW(ApplyAssignment("features.max_num_features", &c), InputError);
  EXPECT_EQ(c.features.max_num_features, 16000);
}

TEST(Config, DumpReadsBackToTheSameValues) {
  Config a;
  ApplyAssignment("features.peak_threshold=0.0031", &a);
  ApplyAssignment("sfm.mapper=global", &a);
  const auto path = std::filesystem::temp_directory_path() / "handrig_config_test.yaml";
  std::ofstream(path) << DumpConfig(a);
  Config b;
  LoadConfigFile(path, &b);
  for (const auto& section : ConfigSections())
    EXPECT_EQ(CanonicalText(a.SectionFields(section)), CanonicalText(b.SectionFields(section)))
        << section;
  EXPECT_DOUBLE_EQ(b.features.peak_threshold, 0.0031);
  std::filesystem::remove(path);
}

TEST(Config, FileWithUnknownKeyNamesIt) {
  const auto path = std::filesystem::temp_directory_path() / "handrig_config_bad.yaml";
  std::ofstream(path) << "features:\n  max_num_featurs: 100\n";
  Config c;
  try {
    LoadConfigFile(path, &c);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("features.max_num_featurs"), std::string::npos);
  }
  std::filesystem::remove(path);
}

TEST(Config, WorkspaceConfigFromAnotherVersionOnlyWarns) {
  const auto path = std::filesystem::temp_directory_path() / "handrig_config_other_version.yaml";
  std::ofstream(path) << "future_stage:\n  knob: 3\nfeatures:\n  old_knob: 1\n  max_num_features: 777\n";
  Config c;
  EXPECT_THROW(LoadConfigFile(path, &c), InputError);
  Config lenient;
  LoadConfigFile(path, &lenient, UnknownKeys::kWarn);
  EXPECT_EQ(lenient.features.max_num_features, 777);
  std::filesystem::remove(path);
}

TEST(Config, ShippedConfigsLoadAndPassCheck) {
  for (const char* name : {"default.yaml", "fast.yaml", "quality.yaml"}) {
    Config c;
    LoadConfigFile(std::filesystem::path(HANDRIG_SOURCE_DIR) / "configs" / name, &c);
    EXPECT_NO_THROW(c.Check()) << name;
  }
}

TEST(Config, CheckRejectsOutOfRangeValues) {
  Config c;
  c.sfm.min_registered_fraction = 1.5;
  EXPECT_THROW(c.Check(), InputError);
}

}  // namespace
}  // namespace handrig
