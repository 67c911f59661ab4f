#include <gtest/gtest.h>
#include <sqlite3.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <vector>

#include "handrig/colmap/colmap.h"

namespace handrig {
namespace {

// x y a11 a12 a21 a22 with the affine shape of an upright feature of scale s.
std::array<float, 6> Feature(float x, float y, float s) { return {x, y, s, 0, 0, s}; }

TEST(DropBorderFeatures, RemovesKeypointsAndDescriptorsTogether) {
  const auto dir = std::filesystem::temp_directory_path() / "handrig_colmap_border";
  std::filesystem::create_directories(dir);
  const auto database = dir / "features.db";
  // A 100 x 80 camera; COLMAP itself creates the database.
  CreateDatabase(database, {{1, 100, 80, 90.0}}, {{1, 1, "a.jpg"}}, dir / "log.txt");
  const std::vector<std::array<float, 6>> features = {
      Feature(50, 40, 2),    // inside: kept
      Feature(50, 79, 2),    // 1 px above the bottom, scale 2: removed
      Feature(1.5f, 40, 1),  // 1.5 px from the left, scale 1: kept
      Feature(98.5f, 40, 2)  // 1.5 px from the right, scale 2: removed
  };
  std::vector<uint8_t> descriptors(features.size() * 128);
  for (size_t r = 0; r < features.size(); ++r)
    std::fill_n(descriptors.begin() + 128 * r, 128, static_cast<uint8_t>(10 + r));
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(database.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* insert = nullptr;
  sqlite3_prepare_v2(db, "INSERT INTO keypoints VALUES (1, 4, 6, ?)", -1, &insert, nullptr);
  sqlite3_bind_blob(insert, 1, features.data(), static_cast<int>(features.size() * 24),
                    SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(insert), SQLITE_DONE);
  sqlite3_finalize(insert);
  sqlite3_prepare_v2(db, "INSERT INTO descriptors VALUES (1, 4, 128, ?)", -1, &insert, nullptr);
  sqlite3_bind_blob(insert, 1, descriptors.data(), static_cast<int>(descriptors.size()),
                    SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(insert), SQLITE_DONE);
  sqlite3_finalize(insert);
  sqlite3_close(db);

  EXPECT_EQ(DropBorderFeatures(database, 1.0), 2);

  ASSERT_EQ(sqlite3_open(database.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* k = nullptr;
  sqlite3_prepare_v2(db, "SELECT rows, data FROM keypoints WHERE image_id = 1", -1, &k, nullptr);
  ASSERT_EQ(sqlite3_step(k), SQLITE_ROW);
  ASSERT_EQ(sqlite3_column_int(k, 0), 2);
  const auto* kept = static_cast<const float*>(sqlite3_column_blob(k, 1));
  EXPECT_EQ(kept[0], 50.0f);
  EXPECT_EQ(kept[6], 1.5f);
  sqlite3_finalize(k);
  sqlite3_stmt* d = nullptr;
  sqlite3_prepare_v2(db, "SELECT rows, data FROM descriptors WHERE image_id = 1", -1, &d, nullptr);
  ASSERT_EQ(sqlite3_step(d), SQLITE_ROW);
  ASSERT_EQ(sqlite3_column_int(d, 0), 2);
  const auto* bytes = static_cast<const uint8_t*>(sqlite3_column_blob(d, 1));
  EXPECT_EQ(bytes[0], 10);    // the first feature's descriptor
  EXPECT_EQ(bytes[128], 12);  // the third's
  sqlite3_finalize(d);
  sqlite3_close(db);
  EXPECT_EQ(DropBorderFeatures(database, 1.0), 0);  // nothing left to remove
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace handrig
