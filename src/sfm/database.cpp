// Reading (and, for tests, writing) the matches of a COLMAP 3.8 database.
#include "handrig/sfm/database.h"

#include <sqlite3.h>

#include <cstring>

#include "handrig/core/error.h"

namespace handrig {

namespace {

constexpr int64_t kMaxNumImages = 2147483647;

const char* const kHint = "re-run the features and matching stages (run-pipeline --from features)";

class Db {
 public:
  Db(const std::filesystem::path& path, int flags) {
    if (sqlite3_open_v2(path.c_str(), &handle_, flags, nullptr) != SQLITE_OK) {
      const std::string why = handle_ ? sqlite3_errmsg(handle_) : "out of memory";
      sqlite3_close(handle_);
      throw Error("cannot open the COLMAP database " + path.string(), why, kHint);
    }
  }
  ~Db() { sqlite3_close(handle_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  void Exec(const std::string& sql) {
    char* message = nullptr;
    if (sqlite3_exec(handle_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string why = message ? message : "";
      sqlite3_free(message);
      throw Error("COLMAP database query failed: " + sql.substr(0, 80), why, kHint);
    }
  }
  sqlite3* handle() const { return handle_; }

 private:
  sqlite3* handle_ = nullptr;
};

class Statement {
 public:
  Statement(Db& db, const char* sql) {
    if (sqlite3_prepare_v2(db.handle(), sql, -1, &handle_, nullptr) != SQLITE_OK)
      throw Error(std::string("COLMAP database query failed: ") + sql, sqlite3_errmsg(db.handle()),
                  kHint);
  }
  ~Statement() { sqlite3_finalize(handle_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  bool Step() {
    const int rc = sqlite3_step(handle_);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE)
      throw Error("COLMAP database query failed", sqlite3_errmsg(sqlite3_db_handle(handle_)),
                  kHint);
    return rc == SQLITE_ROW;
  }
  void Reset() {
    sqlite3_reset(handle_);
    sqlite3_clear_bindings(handle_);
  }
  sqlite3_stmt* get() const { return handle_; }

  int64_t Int(int col) const { return sqlite3_column_int64(handle_, col); }
  std::string Text(int col) const {
    const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(handle_, col));
    return t ? t : "";
  }
  // The blob of column `col` as `count` values of T; an empty blob (NULL) gives an empty vector.
  template <class T>
  std::vector<T> Blob(int col, size_t count, const std::string& what) const {
    const int bytes = sqlite3_column_bytes(handle_, col);
    const void* data = sqlite3_column_blob(handle_, col);
    if (bytes == 0 || data == nullptr) return {};
    if (static_cast<size_t>(bytes) != count * sizeof(T))
      throw Error("the COLMAP database is garbled",
                  what + ": " + std::to_string(bytes) + " bytes, expected " +
                      std::to_string(count * sizeof(T)),
                  kHint);
    std::vector<T> out(count);
    std::memcpy(out.data(), data, bytes);
    return out;
  }

 private:
  sqlite3_stmt* handle_ = nullptr;
};

// A row-major 3x3 float64 blob (checked on COLMAP 3.8's output: the stored F fits its inlier
// matches read this way); zero when the column is NULL.
Eigen::Matrix3d Matrix3Blob(const Statement& s, int col, const std::string& what) {
  const std::vector<double> v = s.Blob<double>(col, 9, what);
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  if (!v.empty())
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) = v[3 * r + c];
  return m;
}

void ReadCameras(Db& db, MatchDatabase* data) {
  Statement s(db,
              "SELECT camera_id, model, width, height, params, prior_focal_length FROM cameras");
  while (s.Step()) {
    Camera camera;
    camera.id = static_cast<uint32_t>(s.Int(0));
    const int model_id = static_cast<int>(s.Int(1));
    if (model_id < 0 || model_id > static_cast<int>(CameraModel::kOpenCV))
      throw Error(
          "the COLMAP database has a camera model handrig does not support",
          "camera " + std::to_string(camera.id) + " has model id " + std::to_string(model_id),
          "handrig creates SIMPLE_RADIAL cameras: " + std::string(kHint));
    camera.model = static_cast<CameraModel>(model_id);
    camera.width = static_cast<int>(s.Int(2));
    camera.height = static_cast<int>(s.Int(3));
    camera.params = s.Blob<double>(4, NumCameraParams(camera.model),
                                   "params of camera " + std::to_string(camera.id));
    if (camera.params.empty() || camera.width <= 0 || camera.height <= 0)
      throw Error("the COLMAP database has a camera without parameters",
                  "camera " + std::to_string(camera.id), kHint);
    data->prior_focal[camera.id] = s.Int(5) != 0;
    data->cameras[camera.id] = camera;
  }
}

void ReadImages(Db& db, MatchDatabase* data) {
  Statement s(db, "SELECT image_id, name, camera_id FROM images");
  while (s.Step()) {
    DbImage image;
    image.image_id = static_cast<uint32_t>(s.Int(0));
    image.name = s.Text(1);
    image.camera_id = static_cast<uint32_t>(s.Int(2));
    if (!data->cameras.count(image.camera_id))
      throw Error("the COLMAP database is inconsistent",
                  "image " + image.name + " refers to a missing camera", kHint);
    data->images[image.image_id] = std::move(image);
  }
  Statement k(db, "SELECT image_id, rows, cols, data FROM keypoints");
  while (k.Step()) {
    const auto id = static_cast<uint32_t>(k.Int(0));
    const auto rows = static_cast<size_t>(k.Int(1));
    const auto cols = static_cast<size_t>(k.Int(2));
    const auto it = data->images.find(id);
    if (it == data->images.end() || rows == 0) continue;
    if (cols != 2 && cols != 4 && cols != 6)
      throw Error(
          "the COLMAP database is garbled",
          "keypoints of image " + it->second.name + " have " + std::to_string(cols) + " columns",
          kHint);
    const std::vector<float> v = k.Blob<float>(3, rows * cols, "keypoints of " + it->second.name);
    auto& kp = it->second.keypoints;
    kp.resize(rows);
    for (size_t r = 0; r < rows && !v.empty(); ++r) kp[r] = {v[r * cols], v[r * cols + 1]};
  }
}

void ReadTwoViewGeometries(Db& db, MatchDatabase* data) {
  Statement s(db,
              "SELECT pair_id, rows, cols, data, config, F, E, H FROM two_view_geometries "
              "WHERE rows > 0");
  while (s.Step()) {
    DbTwoViewGeometry g;
    std::tie(g.image_id1, g.image_id2) = ImageIdsOfPair(s.Int(0));
    const auto rows = static_cast<size_t>(s.Int(1));
    const std::string what =
        "two-view geometry " + std::to_string(g.image_id1) + "-" + std::to_string(g.image_id2);
    if (s.Int(2) != 2)
      throw Error("the COLMAP database is garbled", what + ": not 2 columns", kHint);
    const auto* i1 = data->images.count(g.image_id1) ? &data->images.at(g.image_id1) : nullptr;
    const auto* i2 = data->images.count(g.image_id2) ? &data->images.at(g.image_id2) : nullptr;
    if (!i1 || !i2)
      throw Error("the COLMAP database is inconsistent", what + ": unknown image", kHint);
    const std::vector<uint32_t> m = s.Blob<uint32_t>(3, rows * 2, what);
    g.config = static_cast<TwoViewConfig>(s.Int(4));
    g.F = Matrix3Blob(s, 5, what + " F");
    g.E = Matrix3Blob(s, 6, what + " E");
    g.H = Matrix3Blob(s, 7, what + " H");
    g.inliers.reserve(rows);
    for (size_t r = 0; r < rows && !m.empty(); ++r) {
      if (m[2 * r] >= i1->keypoints.size() || m[2 * r + 1] >= i2->keypoints.size())
        throw Error("the COLMAP database is inconsistent", what + ": a match to a missing keypoint",
                    kHint);
      g.inliers.emplace_back(m[2 * r], m[2 * r + 1]);
    }
    if (!g.inliers.empty()) data->pairs.push_back(std::move(g));
  }
}

// COLMAP 3.8's schema (database.cc), so that COLMAP can open what we write.
const char* const kSchema = R"(
CREATE TABLE IF NOT EXISTS cameras (camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
  model INTEGER NOT NULL, width INTEGER NOT NULL, height INTEGER NOT NULL, params BLOB,
  prior_focal_length INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS images (image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
  name TEXT NOT NULL UNIQUE, camera_id INTEGER NOT NULL, prior_qw REAL, prior_qx REAL,
  prior_qy REAL, prior_qz REAL, prior_tx REAL, prior_ty REAL, prior_tz REAL,
  CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647),
  FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));
CREATE UNIQUE INDEX IF NOT EXISTS index_name ON images(name);
CREATE TABLE IF NOT EXISTS keypoints (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL,
  cols INTEGER NOT NULL, data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS descriptors (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL,
  cols INTEGER NOT NULL, data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS matches (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL,
  cols INTEGER NOT NULL, data BLOB);
CREATE TABLE IF NOT EXISTS two_view_geometries (pair_id INTEGER PRIMARY KEY NOT NULL,
  rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB, config INTEGER NOT NULL, F BLOB, E BLOB,
  H BLOB, qvec BLOB, tvec BLOB);
)";

void BindMatrix(Statement& s, int col, const Eigen::Matrix3d& m) {
  double v[9];  // row-major, as COLMAP
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v[3 * r + c] = m(r, c);
  sqlite3_bind_blob(s.get(), col, v, sizeof v, SQLITE_TRANSIENT);
}

}  // namespace

int64_t PairId(uint32_t image_id1, uint32_t image_id2) {
  if (image_id1 > image_id2) std::swap(image_id1, image_id2);
  return kMaxNumImages * static_cast<int64_t>(image_id1) + image_id2;
}

std::pair<uint32_t, uint32_t> ImageIdsOfPair(int64_t pair_id) {
  return {static_cast<uint32_t>(pair_id / kMaxNumImages),
          static_cast<uint32_t>(pair_id % kMaxNumImages)};
}

MatchDatabase ReadMatchDatabase(const std::filesystem::path& database) {
  if (!std::filesystem::exists(database))
    throw Error("the COLMAP database " + database.string() + " is missing", "", kHint);
  Db db(database, SQLITE_OPEN_READONLY);
  MatchDatabase data;
  ReadCameras(db, &data);
  ReadImages(db, &data);
  ReadTwoViewGeometries(db, &data);
  return data;
}

std::map<uint32_t, SiftDescriptors> ReadSiftDescriptors(const std::filesystem::path& database) {
  if (!std::filesystem::exists(database))
    throw Error("the COLMAP database " + database.string() + " is missing", "", kHint);
  Db db(database, SQLITE_OPEN_READONLY);
  std::map<uint32_t, SiftDescriptors> out;
  Statement s(db, "SELECT image_id, rows, cols, data FROM descriptors");
  while (s.Step()) {
    const auto id = static_cast<uint32_t>(s.Int(0));
    const auto rows = static_cast<size_t>(s.Int(1));
    const std::string what = "descriptors of image " + std::to_string(id);
    if (rows == 0) continue;
    if (s.Int(2) != SiftDescriptors::ColsAtCompileTime)
      throw Error("the COLMAP database is garbled", what + ": not 128 columns", kHint);
    const std::vector<uint8_t> v = s.Blob<uint8_t>(3, rows * 128, what);
    if (v.empty()) continue;
    out[id] = Eigen::Map<const SiftDescriptors>(v.data(), static_cast<Eigen::Index>(rows), 128);
  }
  return out;
}

void WriteSiftDescriptors(const std::filesystem::path& database,
                          const std::map<uint32_t, SiftDescriptors>& descriptors) {
  Db db(database, SQLITE_OPEN_READWRITE);
  db.Exec("BEGIN");
  Statement s(db, "INSERT OR REPLACE INTO descriptors VALUES (?, ?, 128, ?)");
  for (const auto& [id, d] : descriptors) {
    sqlite3_bind_int64(s.get(), 1, id);
    sqlite3_bind_int64(s.get(), 2, d.rows());
    sqlite3_bind_blob(s.get(), 3, d.data(), static_cast<int>(d.size()), SQLITE_TRANSIENT);
    s.Step();
    s.Reset();
  }
  db.Exec("COMMIT");
}

void WriteMatchDatabase(const std::filesystem::path& database, const MatchDatabase& data) {
  std::filesystem::remove(database);
  Db db(database, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  db.Exec(kSchema);
  db.Exec("BEGIN");
  Statement camera(db, "INSERT INTO cameras VALUES (?, ?, ?, ?, ?, ?)");
  for (const auto& [id, c] : data.cameras) {
    sqlite3_bind_int64(camera.get(), 1, id);
    sqlite3_bind_int(camera.get(), 2, static_cast<int>(c.model));
    sqlite3_bind_int(camera.get(), 3, c.width);
    sqlite3_bind_int(camera.get(), 4, c.height);
    sqlite3_bind_blob(camera.get(), 5, c.params.data(),
                      static_cast<int>(c.params.size() * sizeof(double)), SQLITE_TRANSIENT);
    const auto prior = data.prior_focal.find(id);
    sqlite3_bind_int(camera.get(), 6, prior != data.prior_focal.end() && prior->second);
    camera.Step();
    camera.Reset();
  }
  Statement image(db, "INSERT INTO images(image_id, name, camera_id) VALUES (?, ?, ?)");
  Statement keypoints(db, "INSERT INTO keypoints VALUES (?, ?, 2, ?)");
  for (const auto& [id, i] : data.images) {
    sqlite3_bind_int64(image.get(), 1, id);
    sqlite3_bind_text(image.get(), 2, i.name.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(image.get(), 3, i.camera_id);
    image.Step();
    image.Reset();
    std::vector<float> xy;
    for (const Eigen::Vector2d& p : i.keypoints) {
      xy.push_back(static_cast<float>(p.x()));
      xy.push_back(static_cast<float>(p.y()));
    }
    sqlite3_bind_int64(keypoints.get(), 1, id);
    sqlite3_bind_int64(keypoints.get(), 2, static_cast<int64_t>(i.keypoints.size()));
    sqlite3_bind_blob(keypoints.get(), 3, xy.data(), static_cast<int>(xy.size() * sizeof(float)),
                      SQLITE_TRANSIENT);
    keypoints.Step();
    keypoints.Reset();
  }
  Statement pair(db, "INSERT INTO two_view_geometries VALUES (?, ?, 2, ?, ?, ?, ?, ?, NULL, NULL)");
  for (const DbTwoViewGeometry& g : data.pairs) {
    HR_CHECK(g.image_id1 < g.image_id2,
             "two-view geometries are stored with image_id1 < image_id2");
    std::vector<uint32_t> m;
    for (const auto& [a, b] : g.inliers) {
      m.push_back(a);
      m.push_back(b);
    }
    sqlite3_bind_int64(pair.get(), 1, PairId(g.image_id1, g.image_id2));
    sqlite3_bind_int64(pair.get(), 2, static_cast<int64_t>(g.inliers.size()));
    sqlite3_bind_blob(pair.get(), 3, m.data(), static_cast<int>(m.size() * sizeof(uint32_t)),
                      SQLITE_TRANSIENT);
    sqlite3_bind_int(pair.get(), 4, static_cast<int>(g.config));
    BindMatrix(pair, 5, g.F);
    BindMatrix(pair, 6, g.E);
    BindMatrix(pair, 7, g.H);
    pair.Step();
    pair.Reset();
  }
  db.Exec("COMMIT");
}

}  // namespace handrig
