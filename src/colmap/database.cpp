// The COLMAP database (SQLite), as COLMAP 3.8 lays it out: we create it with COLMAP itself and
// add our cameras and images; we read counts back for the stage summaries.
#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "handrig/colmap/colmap.h"
#include "handrig/core/error.h"
#include "handrig/core/subprocess.h"

namespace handrig {

namespace {

constexpr int kSimpleRadialModelId = 2;
constexpr int64_t kMaxNumImages = 2147483647;

struct Db {
  explicit Db(const std::filesystem::path& path, int flags) {
    if (sqlite3_open_v2(path.c_str(), &handle, flags, nullptr) != SQLITE_OK) {
      const std::string why = handle ? sqlite3_errmsg(handle) : "out of memory";
      sqlite3_close(handle);
      throw Error("cannot open the COLMAP database " + path.string(), why,
                  "re-run the features stage (run-pipeline --from features)");
    }
  }
  ~Db() { sqlite3_close(handle); }
  void Exec(const std::string& sql) {
    char* message = nullptr;
    if (sqlite3_exec(handle, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string why = message ? message : "";
      sqlite3_free(message);
      throw Error("COLMAP database query failed: " + sql, why);
    }
  }
  sqlite3* handle = nullptr;
};

struct Statement {
  Statement(Db& db, const char* sql) {
    if (sqlite3_prepare_v2(db.handle, sql, -1, &handle, nullptr) != SQLITE_OK)
      throw Error(std::string("COLMAP database query failed: ") + sql, sqlite3_errmsg(db.handle));
  }
  ~Statement() { sqlite3_finalize(handle); }
  bool Step() {
    const int rc = sqlite3_step(handle);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE)
      throw Error("COLMAP database query failed", sqlite3_errmsg(sqlite3_db_handle(handle)));
    return rc == SQLITE_ROW;
  }
  void Reset() { sqlite3_reset(handle); }
  sqlite3_stmt* handle = nullptr;
};

}  // namespace

void CreateDatabase(const std::filesystem::path& database, const std::vector<CameraPrior>& cameras,
                    const std::vector<ImageEntry>& images, const std::filesystem::path& log_file) {
  std::filesystem::remove(database);
  RequireSuccess(RunProcess({"colmap", "database_creator", "--database_path", database.string(),
                             "--log_to_stderr", "1"},
                            log_file),
                 "colmap database_creator", "check that colmap 3.8 is installed", log_file);
  Db db(database, SQLITE_OPEN_READWRITE);
  db.Exec("BEGIN");
  Statement camera(db, "INSERT INTO cameras VALUES (?, ?, ?, ?, ?, 1)");
  for (const CameraPrior& c : cameras) {
    // SIMPLE_RADIAL: f, cx, cy, k. Pixel centres sit at +0.5 in COLMAP, so the centre is w/2.
    const double params[4] = {c.focal_px, c.width / 2.0, c.height / 2.0, 0.0};
    sqlite3_bind_int64(camera.handle, 1, c.camera_id);
    sqlite3_bind_int(camera.handle, 2, kSimpleRadialModelId);
    sqlite3_bind_int(camera.handle, 3, c.width);
    sqlite3_bind_int(camera.handle, 4, c.height);
    sqlite3_bind_blob(camera.handle, 5, params, sizeof params, SQLITE_TRANSIENT);
    camera.Step();
    camera.Reset();
  }
  Statement image(db, "INSERT INTO images(image_id, name, camera_id) VALUES (?, ?, ?)");
  for (const ImageEntry& i : images) {
    sqlite3_bind_int64(image.handle, 1, i.image_id);
    sqlite3_bind_text(image.handle, 2, i.name.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(image.handle, 3, i.camera_id);
    image.Step();
    image.Reset();
  }
  db.Exec("COMMIT");
}

namespace {

// The rows of one image's keypoints (rows x cols floats) whose centre is at least `scales` times
// the feature's scale inside the image. COLMAP's keypoint rows: x y scale orientation, or x y a11
// a12 a21 a22 (the affine shape, scale = sqrt |det|).
std::vector<int> FeaturesInside(const float* keypoints, int rows, int cols, int width, int height,
                                double scales) {
  std::vector<int> inside;
  for (int r = 0; r < rows; ++r) {
    const float* k = keypoints + static_cast<size_t>(r) * cols;
    const double scale = cols == 4 ? k[2] : std::sqrt(std::abs(k[2] * k[5] - k[3] * k[4]));
    const double border = std::min({k[0], k[1], width - k[0], height - k[1]});
    if (border >= scales * scale) inside.push_back(r);
  }
  return inside;
}

// The rows `keep` of a row-major blob of rows of `row_bytes` bytes.
std::vector<uint8_t> KeepRows(const void* blob, size_t row_bytes, const std::vector<int>& keep) {
  const auto* bytes = static_cast<const uint8_t*>(blob);
  std::vector<uint8_t> out;
  out.reserve(keep.size() * row_bytes);
  for (int r : keep) out.insert(out.end(), bytes + r * row_bytes, bytes + (r + 1) * row_bytes);
  return out;
}

}  // namespace

int DropBorderFeatures(const std::filesystem::path& database, double scales) {
  Db db(database, SQLITE_OPEN_READWRITE);
  std::vector<std::array<int64_t, 3>> images;  // id, width, height
  Statement list(db,
                 "SELECT images.image_id, width, height FROM images JOIN cameras ON "
                 "images.camera_id = cameras.camera_id");
  while (list.Step())
    images.push_back({sqlite3_column_int64(list.handle, 0), sqlite3_column_int(list.handle, 1),
                      sqlite3_column_int(list.handle, 2)});
  Statement read(db,
                 "SELECT k.rows, k.cols, k.data, d.cols, d.data FROM keypoints k JOIN descriptors "
                 "d ON k.image_id = d.image_id WHERE k.image_id = ? AND k.rows > 0 AND k.rows = "
                 "d.rows AND k.cols IN (4, 6)");
  Statement update_keypoints(db, "UPDATE keypoints SET rows = ?, data = ? WHERE image_id = ?");
  Statement update_descriptors(db, "UPDATE descriptors SET rows = ?, data = ? WHERE image_id = ?");
  const auto update = [](Statement& s, int64_t id, size_t rows, const std::vector<uint8_t>& data) {
    sqlite3_bind_int64(s.handle, 1, static_cast<int64_t>(rows));
    sqlite3_bind_blob(s.handle, 2, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int64(s.handle, 3, id);
    s.Step();
    s.Reset();
  };
  int dropped = 0;
  db.Exec("BEGIN");
  for (const auto& [id, width, height] : images) {
    sqlite3_bind_int64(read.handle, 1, id);
    if (!read.Step()) {
      read.Reset();
      continue;
    }
    const int rows = sqlite3_column_int(read.handle, 0), cols = sqlite3_column_int(read.handle, 1);
    const int dims = sqlite3_column_int(read.handle, 3);
    const void* keypoints = sqlite3_column_blob(read.handle, 2);
    const void* descriptors = sqlite3_column_blob(read.handle, 4);
    if (!keypoints || !descriptors || sqlite3_column_bytes(read.handle, 2) != rows * cols * 4 ||
        sqlite3_column_bytes(read.handle, 4) != rows * dims)
      throw Error("the COLMAP database is garbled",
                  "image " + std::to_string(id) + ": keypoints or descriptors of the wrong size",
                  "re-run the features stage (run-pipeline --from features)");
    const std::vector<int> keep =
        FeaturesInside(static_cast<const float*>(keypoints), rows, cols, static_cast<int>(width),
                       static_cast<int>(height), scales);
    const std::vector<uint8_t> kept_keypoints = KeepRows(keypoints, cols * sizeof(float), keep);
    const std::vector<uint8_t> kept_descriptors = KeepRows(descriptors, dims, keep);
    read.Reset();
    if (static_cast<int>(keep.size()) == rows) continue;
    update(update_keypoints, id, keep.size(), kept_keypoints);
    update(update_descriptors, id, keep.size(), kept_descriptors);
    dropped += rows - static_cast<int>(keep.size());
  }
  db.Exec("COMMIT");
  return dropped;
}

DatabaseStats ReadDatabaseStats(const std::filesystem::path& database) {
  if (!std::filesystem::exists(database))
    throw Error("the COLMAP database " + database.string() + " is missing");
  Db db(database, SQLITE_OPEN_READONLY);
  DatabaseStats stats;
  Statement keypoints(db,
                      "SELECT images.name, IFNULL(keypoints.rows, 0) FROM images LEFT JOIN "
                      "keypoints ON images.image_id = keypoints.image_id");
  while (keypoints.Step()) {
    const auto* name = reinterpret_cast<const char*>(sqlite3_column_text(keypoints.handle, 0));
    stats.keypoints_per_image[name ? name : ""] = sqlite3_column_int(keypoints.handle, 1);
  }
  stats.images = static_cast<int>(stats.keypoints_per_image.size());
  Statement matches(db, "SELECT COUNT(*) FROM matches WHERE rows > 0");
  if (matches.Step()) stats.matched_pairs = sqlite3_column_int(matches.handle, 0);
  Statement verified(
      db, "SELECT COUNT(*), IFNULL(AVG(rows), 0) FROM two_view_geometries WHERE rows > 0");
  if (verified.Step()) {
    stats.verified_pairs = sqlite3_column_int(verified.handle, 0);
    stats.mean_inliers = sqlite3_column_double(verified.handle, 1);
  }
  std::map<int64_t, std::string> names;
  Statement images(db, "SELECT image_id, name FROM images");
  while (images.Step()) {
    const auto* name = reinterpret_cast<const char*>(sqlite3_column_text(images.handle, 1));
    names[sqlite3_column_int64(images.handle, 0)] = name ? name : "";
    stats.verified_pairs_per_image[name ? name : ""] = 0;
  }
  Statement pairs(db, "SELECT pair_id FROM two_view_geometries WHERE rows > 0");
  while (pairs.Step()) {
    // COLMAP's pair id: image_id1 * 2147483647 + image_id2, with image_id1 < image_id2.
    const int64_t pair_id = sqlite3_column_int64(pairs.handle, 0);
    for (const int64_t id : {pair_id / kMaxNumImages, pair_id % kMaxNumImages})
      if (const auto it = names.find(id); it != names.end())
        ++stats.verified_pairs_per_image[it->second];
  }
  return stats;
}

}  // namespace handrig
