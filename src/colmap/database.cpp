// The COLMAP database (SQLite), as COLMAP 3.8 lays it out: we create it with COLMAP itself and
// add our cameras and images; we read counts back for the stage summaries.
#include <sqlite3.h>

#include <memory>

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
  Statement verified(db, "SELECT COUNT(*), IFNULL(AVG(rows), 0) FROM two_view_geometries WHERE rows > 0");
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
      if (const auto it = names.find(id); it != names.end()) ++stats.verified_pairs_per_image[it->second];
  }
  return stats;
}

}  // namespace handrig
