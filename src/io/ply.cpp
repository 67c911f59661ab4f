#include "handrig/io/ply.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"

namespace handrig {

static_assert(std::endian::native == std::endian::little, "binary writers assume little-endian");

namespace fs = std::filesystem;

namespace {

const char* const kRewriteHint = "the file is damaged; re-run the stage that wrote it";

[[noreturn]] void ThrowBadPly(const fs::path& path, const std::string& why) {
  throw Error("cannot read PLY file " + path.string(), why, kRewriteHint);
}

// ---- header ----

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };
enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // of the values (of the items, for a list)
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // lists only
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;

  int Find(std::string_view property) const {
    for (size_t i = 0; i < properties.size(); ++i)
      if (properties[i].name == property) return static_cast<int>(i);
    return -1;
  }
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t data_offset = 0;  // bytes from the start of the file
};

size_t TypeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  HR_CHECK(false, "unknown PLY type");
}

bool IsFloatType(PlyType t) { return t == PlyType::kFloat32 || t == PlyType::kFloat64; }

bool ParseType(const std::string& name, PlyType* type) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, t] : kNames)
    if (name == n) {
      *type = t;
      return true;
    }
  return false;
}

PlyType RequireType(const std::string& name, const fs::path& path) {
  PlyType t;
  if (!ParseType(name, &t)) ThrowBadPly(path, "unknown property type '" + name + "'");
  return t;
}

PlyFormat ParseFormat(const std::string& name, const fs::path& path) {
  if (name == "ascii") return PlyFormat::kAscii;
  if (name == "binary_little_endian") return PlyFormat::kBinaryLittleEndian;
  if (name == "binary_big_endian") return PlyFormat::kBinaryBigEndian;
  ThrowBadPly(path, "unknown format '" + name + "'");
}

PlyProperty ParseProperty(std::istringstream& words, const fs::path& path) {
  PlyProperty p;
  std::string type;
  words >> type;
  if (type == "list") {
    std::string count_type, item_type;
    words >> count_type >> item_type;
    p.is_list = true;
    p.count_type = RequireType(count_type, path);
    if (IsFloatType(p.count_type)) ThrowBadPly(path, "a list count must be an integer type");
    p.type = RequireType(item_type, path);
  } else {
    p.type = RequireType(type, path);
  }
  if (!(words >> p.name)) ThrowBadPly(path, "a property has no name");
  return p;
}

// Reads the header lines up to and including "end_header".
PlyHeader ParseHeader(const std::string& bytes, const fs::path& path) {
  if (bytes.rfind("ply", 0) != 0) ThrowBadPly(path, "it does not start with 'ply'");
  PlyHeader header;
  bool have_format = false;
  size_t pos = 0;
  while (true) {
    const size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) ThrowBadPly(path, "the header has no 'end_header' line");
    std::istringstream words(bytes.substr(pos, eol - pos));
    pos = eol + 1;
    std::string keyword;
    words >> keyword;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      std::string format;
      words >> format;
      header.format = ParseFormat(format, path);
      have_format = true;
    } else if (keyword == "element") {
      PlyElement e;
      if (!(words >> e.name >> e.count)) ThrowBadPly(path, "malformed element line");
      header.elements.push_back(std::move(e));
    } else if (keyword == "property") {
      if (header.elements.empty()) ThrowBadPly(path, "a property comes before any element");
      header.elements.back().properties.push_back(ParseProperty(words, path));
    }  // "ply", "comment", "obj_info" and blank lines carry nothing we need
  }
  if (!have_format) ThrowBadPly(path, "the header has no format line");
  header.data_offset = pos;
  return header;
}

// ---- body ----

// Yields the body's values one by one, as doubles, whatever the format.
class PlyValueReader {
 public:
  PlyValueReader(const std::string& bytes, size_t offset, PlyFormat format, const fs::path& path)
      : bytes_(bytes), pos_(offset), format_(format), path_(path) {}

  double Read(PlyType type) {
    return format_ == PlyFormat::kAscii ? ReadAscii() : ReadBinary(type);
  }

  // A list's item count: a non-negative integer of sensible size.
  uint64_t ReadCount(PlyType type) {
    const double n = Read(type);
    if (!(n >= 0) || n != std::floor(n) || n > 1e6) ThrowBadPly(path_, "malformed list length");
    return static_cast<uint64_t>(n);
  }

  const fs::path& path() const { return path_; }

 private:
  double ReadAscii() {
    while (pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_]))) ++pos_;
    if (pos_ >= bytes_.size()) Truncated();
    const char* begin = bytes_.data() + pos_;
    double value = 0;
    const auto [end, ec] = std::from_chars(begin, bytes_.data() + bytes_.size(), value);
    const bool separated =
        end == bytes_.data() + bytes_.size() || std::isspace(static_cast<unsigned char>(*end));
    if (ec != std::errc() || !separated)
      ThrowBadPly(path_, "malformed number at byte " + std::to_string(pos_));
    pos_ = end - bytes_.data();
    return value;
  }

  double ReadBinary(PlyType type) {
    const size_t size = TypeSize(type);
    if (bytes_.size() - pos_ < size) Truncated();
    char raw[8];
    std::memcpy(raw, bytes_.data() + pos_, size);
    pos_ += size;
    if (format_ == PlyFormat::kBinaryBigEndian) std::reverse(raw, raw + size);
    return Decode(type, raw);
  }

  template <class T>
  static double As(const char* raw) {
    T v;
    std::memcpy(&v, raw, sizeof(T));
    return static_cast<double>(v);
  }

  static double Decode(PlyType type, const char* raw) {
    switch (type) {
      case PlyType::kInt8:
        return As<int8_t>(raw);
      case PlyType::kUint8:
        return As<uint8_t>(raw);
      case PlyType::kInt16:
        return As<int16_t>(raw);
      case PlyType::kUint16:
        return As<uint16_t>(raw);
      case PlyType::kInt32:
        return As<int32_t>(raw);
      case PlyType::kUint32:
        return As<uint32_t>(raw);
      case PlyType::kFloat32:
        return As<float>(raw);
      case PlyType::kFloat64:
        return As<double>(raw);
    }
    HR_CHECK(false, "unknown PLY type");
  }

  [[noreturn]] void Truncated() const {
    throw Error("PLY file " + path_.string() + " is truncated",
                "it ends before all elements announced in its header", kRewriteHint);
  }

  const std::string& bytes_;
  size_t pos_;
  PlyFormat format_;
  const fs::path& path_;
};

void SkipProperty(const PlyProperty& p, PlyValueReader& in) {
  const uint64_t n = p.is_list ? in.ReadCount(p.count_type) : 1;
  for (uint64_t i = 0; i < n; ++i) in.Read(p.type);
}

void SkipElement(const PlyElement& e, PlyValueReader& in) {
  for (uint64_t i = 0; i < e.count; ++i)
    for (const PlyProperty& p : e.properties) SkipProperty(p, in);
}

uint8_t ToColorByte(double v, PlyType type) {
  const double scaled = IsFloatType(type) ? v * 255.0 : v;
  return static_cast<uint8_t>(std::clamp(std::round(scaled), 0.0, 255.0));
}

// Which slot of the vertex record each property fills: 0-2 position, 3-5 normal, 6-8 colour.
constexpr const char* kVertexSlots[9] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"};

struct Vertices {
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<std::array<uint8_t, 3>> colors;
};

bool HasAllSlots(const std::vector<int>& slot_of_property, int first) {
  for (int s = first; s < first + 3; ++s)
    if (std::find(slot_of_property.begin(), slot_of_property.end(), s) == slot_of_property.end())
      return false;
  return true;
}

Vertices ReadVertices(const PlyElement& e, PlyValueReader& in) {
  std::vector<int> slot_of_property;
  for (const PlyProperty& p : e.properties) {
    int slot = -1;
    for (int s = 0; s < 9; ++s)
      if (p.name == kVertexSlots[s] && !p.is_list) slot = s;
    slot_of_property.push_back(slot);
  }
  if (!HasAllSlots(slot_of_property, 0))
    ThrowBadPly(in.path(), "the vertex element lacks one of x, y, z");
  const bool has_normals = HasAllSlots(slot_of_property, 3);
  const bool has_colors = HasAllSlots(slot_of_property, 6);
  Vertices v;
  v.positions.resize(e.count);
  if (has_normals) v.normals.resize(e.count);
  if (has_colors) v.colors.resize(e.count);
  for (uint64_t i = 0; i < e.count; ++i) {
    for (size_t k = 0; k < e.properties.size(); ++k) {
      const PlyProperty& p = e.properties[k];
      const int slot = slot_of_property[k];
      if (slot < 0) {
        SkipProperty(p, in);
        continue;
      }
      const double value = in.Read(p.type);
      if (slot < 3)
        v.positions[i][slot] = static_cast<float>(value);
      else if (slot < 6 && has_normals)
        v.normals[i][slot - 3] = static_cast<float>(value);
      else if (slot >= 6 && has_colors)
        v.colors[i][slot - 6] = ToColorByte(value, p.type);
    }
  }
  return v;
}

std::vector<Eigen::Vector3i> ReadFaces(const PlyElement& e, PlyValueReader& in) {
  int index_property = e.Find("vertex_indices");
  if (index_property < 0) index_property = e.Find("vertex_index");
  if (index_property < 0 || !e.properties[index_property].is_list)
    ThrowBadPly(in.path(), "the face element has no list property vertex_indices");
  std::vector<Eigen::Vector3i> faces;
  faces.reserve(e.count);
  std::vector<int> corners;
  for (uint64_t i = 0; i < e.count; ++i) {
    for (int k = 0; k < static_cast<int>(e.properties.size()); ++k) {
      const PlyProperty& p = e.properties[k];
      if (k != index_property) {
        SkipProperty(p, in);
        continue;
      }
      corners.resize(in.ReadCount(p.count_type));
      for (int& c : corners) c = static_cast<int>(in.Read(p.type));
      if (corners.size() < 3) ThrowBadPly(in.path(), "a face has fewer than 3 corners");
      for (size_t c = 1; c + 1 < corners.size(); ++c)
        faces.emplace_back(corners[0], corners[c], corners[c + 1]);
    }
  }
  return faces;
}

void CheckFaceIndices(const std::vector<Eigen::Vector3i>& faces, size_t num_vertices,
                      const fs::path& path) {
  for (const Eigen::Vector3i& f : faces)
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || static_cast<size_t>(f[k]) >= num_vertices)
        ThrowBadPly(path, "a face refers to vertex " + std::to_string(f[k]) + " of " +
                              std::to_string(num_vertices));
}

TriangleMesh ReadPly(const fs::path& path, bool want_faces) {
  const std::string bytes = ReadFile(path);
  const PlyHeader header = ParseHeader(bytes, path);
  PlyValueReader in(bytes, header.data_offset, header.format, path);
  TriangleMesh mesh;
  bool have_vertices = false;
  for (const PlyElement& e : header.elements) {
    if (e.name == "vertex" && !have_vertices) {
      Vertices v = ReadVertices(e, in);
      mesh.vertices = std::move(v.positions);
      mesh.normals = std::move(v.normals);
      mesh.colors = std::move(v.colors);
      have_vertices = true;
    } else if (e.name == "face" && want_faces) {
      const std::vector<Eigen::Vector3i> faces = ReadFaces(e, in);
      mesh.faces.insert(mesh.faces.end(), faces.begin(), faces.end());
    } else {
      SkipElement(e, in);
    }
  }
  if (!have_vertices) ThrowBadPly(path, "it has no vertex element");
  CheckFaceIndices(mesh.faces, mesh.vertices.size(), path);
  return mesh;
}

// ---- writing ----

void Append(std::string* out, const void* data, size_t size) {
  out->append(static_cast<const char*>(data), size);
}

std::string VertexHeader(size_t count, bool normals, bool colors) {
  std::string h = "element vertex " + std::to_string(count) + "\n";
  h += "property float x\nproperty float y\nproperty float z\n";
  if (normals) h += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  return h;
}

void AppendVertices(std::string* out, const std::vector<Eigen::Vector3f>& positions,
                    const std::vector<Eigen::Vector3f>& normals,
                    const std::vector<std::array<uint8_t, 3>>& colors) {
  HR_CHECK(normals.empty() || normals.size() == positions.size(), "normals size");
  HR_CHECK(colors.empty() || colors.size() == positions.size(), "colors size");
  for (size_t i = 0; i < positions.size(); ++i) {
    Append(out, positions[i].data(), 3 * sizeof(float));
    if (!normals.empty()) Append(out, normals[i].data(), 3 * sizeof(float));
    if (!colors.empty()) Append(out, colors[i].data(), 3);
  }
}

}  // namespace

PointCloud ReadPlyPointCloud(const fs::path& path) {
  TriangleMesh mesh = ReadPly(path, /*want_faces=*/false);
  PointCloud cloud{std::move(mesh.vertices), std::move(mesh.normals), std::move(mesh.colors)};
  spdlog::debug("read {} points from {}", cloud.size(), path.string());
  return cloud;
}

TriangleMesh ReadPlyMesh(const fs::path& path) {
  TriangleMesh mesh = ReadPly(path, /*want_faces=*/true);
  spdlog::debug("read {} vertices, {} faces from {}", mesh.vertices.size(), mesh.faces.size(),
                path.string());
  return mesh;
}

void WritePlyPointCloud(const fs::path& path, const PointCloud& cloud) {
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  out += VertexHeader(cloud.size(), cloud.HasNormals(), cloud.HasColors());
  out += "end_header\n";
  AppendVertices(&out, cloud.positions, cloud.normals, cloud.colors);
  WriteFileAtomic(path, out);
}

void WritePlyMesh(const fs::path& path, const TriangleMesh& mesh) {
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  out += VertexHeader(mesh.vertices.size(), !mesh.normals.empty(), !mesh.colors.empty());
  out += "element face " + std::to_string(mesh.faces.size()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  AppendVertices(&out, mesh.vertices, mesh.normals, mesh.colors);
  for (const Eigen::Vector3i& f : mesh.faces) {
    HR_CHECK(f.minCoeff() >= 0 && static_cast<size_t>(f.maxCoeff()) < mesh.vertices.size(),
             "face index out of range");
    const uint8_t three = 3;
    Append(&out, &three, 1);
    Append(&out, f.data(), 3 * sizeof(int));
  }
  WriteFileAtomic(path, out);
}

std::vector<std::vector<uint32_t>> ReadPointVisibility(const fs::path& path) {
  const std::string bytes = ReadFile(path);
  size_t pos = 0;
  const auto truncated = [&] {
    return Error("visibility file " + path.string() + " is truncated",
                 "it ends before all points announced in its header", kRewriteHint);
  };
  const auto read = [&](auto* value) {
    if (bytes.size() - pos < sizeof(*value)) throw truncated();
    std::memcpy(value, bytes.data() + pos, sizeof(*value));
    pos += sizeof(*value);
  };
  // Counts are checked against the bytes left so that garbage never becomes a huge allocation.
  const auto fits = [&](uint64_t n) { return n <= (bytes.size() - pos) / sizeof(uint32_t); };
  uint64_t num_points = 0;
  read(&num_points);
  if (!fits(num_points)) throw truncated();
  std::vector<std::vector<uint32_t>> visibility(num_points);
  for (auto& images : visibility) {
    uint32_t n = 0;
    read(&n);
    if (!fits(n)) throw truncated();
    images.resize(n);
    for (uint32_t& index : images) read(&index);
  }
  if (pos != bytes.size())
    throw Error("cannot read visibility file " + path.string(), "unexpected bytes at the end",
                kRewriteHint);
  return visibility;
}

void WritePointVisibility(const fs::path& path,
                          const std::vector<std::vector<uint32_t>>& visibility) {
  std::string out;
  const uint64_t num_points = visibility.size();
  Append(&out, &num_points, sizeof(num_points));
  for (const auto& images : visibility) {
    const uint32_t n = static_cast<uint32_t>(images.size());
    Append(&out, &n, sizeof(n));
    Append(&out, images.data(), n * sizeof(uint32_t));
  }
  WriteFileAtomic(path, out);
}

}  // namespace handrig
