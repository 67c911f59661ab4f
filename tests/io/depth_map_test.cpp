#include "handrig/io/depth_map.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <fstream>

#include "handrig/core/error.h"
#include "handrig/core/files.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

class DepthMapTest : public ::testing::Test {
 protected:
  DepthMapTest() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("handrig_depth_map_" + std::to_string(getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~DepthMapTest() override { fs::remove_all(dir_); }

  void WriteRaw(const fs::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  }
  std::string ErrorMessage(const fs::path& path) {
    try {
      ReadColmapMap(path);
    } catch (const Error& e) {
      return std::string(e.what()) + " | " + e.why();
    }
    return "";
  }

  fs::path dir_;
};

float FloatAt(const std::string& bytes, size_t offset) {
  float v;
  std::memcpy(&v, bytes.data() + offset, sizeof(v));
  return v;
}

TEST_F(DepthMapTest, WritesColmapLayout) {
  // width 3, height 2: value 10*row + col; element (row, col) is float number row*3 + col.
  FloatMap map = FloatMap::Filled(3, 2, 1);
  for (int row = 0; row < 2; ++row)
    for (int col = 0; col < 3; ++col) map.at(row, col) = 10.0f * row + col;
  const fs::path path = dir_ / "depth.bin";
  WriteColmapMap(path, map);
  const std::string bytes = ReadFile(path);
  ASSERT_EQ(bytes.substr(0, 6), "3&2&1&");
  ASSERT_EQ(bytes.size(), 6u + 6 * 4);
  EXPECT_EQ(FloatAt(bytes, 6 + 4 * 0), 0.0f);   // (0, 0)
  EXPECT_EQ(FloatAt(bytes, 6 + 4 * 2), 2.0f);   // (0, 2)
  EXPECT_EQ(FloatAt(bytes, 6 + 4 * 3), 10.0f);  // (1, 0)
  EXPECT_EQ(FloatAt(bytes, 6 + 4 * 5), 12.0f);  // (1, 2)
}

TEST_F(DepthMapTest, ChannelsArePlanar) {
  // 2x2x3: element (row 1, col 0, ch 2) is float number 2*4 + 1*2 + 0 = 10.
  FloatMap map = FloatMap::Filled(2, 2, 3, -1.0f);
  map.at(1, 0, 2) = 7.5f;
  EXPECT_EQ(map.Index(1, 0, 2), 10u);
  const fs::path path = dir_ / "normal.bin";
  WriteColmapMap(path, map);
  const std::string bytes = ReadFile(path);
  ASSERT_EQ(bytes.substr(0, 6), "2&2&3&");
  EXPECT_EQ(FloatAt(bytes, 6 + 4 * 10), 7.5f);
  EXPECT_EQ(FloatAt(bytes, 6 + 4 * 9), -1.0f);
}

TEST_F(DepthMapTest, RoundTrip) {
  FloatMap map = FloatMap::Filled(5, 4, 3);
  for (size_t i = 0; i < map.data.size(); ++i) map.data[i] = 0.001f * i - 0.01f;
  const fs::path path = dir_ / "sub" / "m.bin";
  WriteColmapMap(path, map);
  const FloatMap read = ReadColmapMap(path);
  EXPECT_EQ(read.width, 5);
  EXPECT_EQ(read.height, 4);
  EXPECT_EQ(read.channels, 3);
  EXPECT_EQ(read.data, map.data);
  EXPECT_EQ(read.at(3, 4, 2), map.data[2 * 20 + 3 * 5 + 4]);
}

TEST_F(DepthMapTest, ReadsHandWrittenFile) {
  std::string bytes = "2&1&1&";
  const float values[2] = {1.5f, -2.0f};
  bytes.append(reinterpret_cast<const char*>(values), sizeof(values));
  WriteRaw(dir_ / "h.bin", bytes);
  const FloatMap map = ReadColmapMap(dir_ / "h.bin");
  EXPECT_EQ(map.at(0, 0), 1.5f);
  EXPECT_EQ(map.at(0, 1), -2.0f);
}

TEST_F(DepthMapTest, RejectsTruncatedFile) {
  WriteColmapMap(dir_ / "d.bin", FloatMap::Filled(3, 2, 1, 1.0f));
  const std::string bytes = ReadFile(dir_ / "d.bin");
  for (size_t cut : {size_t{0}, size_t{3}, size_t{6}, bytes.size() - 1}) {
    WriteRaw(dir_ / "t.bin", bytes.substr(0, cut));
    const std::string message = ErrorMessage(dir_ / "t.bin");
    EXPECT_NE(message.find("t.bin"), std::string::npos) << "cut at " << cut << ": " << message;
  }
  WriteRaw(dir_ / "long.bin", bytes + "x");
  EXPECT_NE(ErrorMessage(dir_ / "long.bin").find("long.bin"), std::string::npos);
}

TEST_F(DepthMapTest, RejectsAbsurdOrMalformedHeaders) {
  for (const char* header :
       {"100000000&2&1&", "3&0&1&", "-3&2&1&", "3&2&1000&", "3&x&1&", "3&2&", "&2&1&", "junk"}) {
    WriteRaw(dir_ / "bad.bin", std::string(header) + std::string(24, '\0'));
    EXPECT_NE(ErrorMessage(dir_ / "bad.bin").find("bad.bin"), std::string::npos) << header;
  }
  EXPECT_NE(ErrorMessage(dir_ / "missing.bin").find("missing.bin"), std::string::npos);
}

TEST_F(DepthMapTest, AtChecksBounds) {
  FloatMap map = FloatMap::Filled(3, 2, 1);
  EXPECT_THROW(map.at(2, 0), InternalError);
  EXPECT_THROW(map.at(0, 3), InternalError);
  EXPECT_THROW(map.at(0, 0, 1), InternalError);
}

}  // namespace
}  // namespace handrig
