#include "handrig/io/ply.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/subprocess.h"
#include "handrig/io/colmap_model.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

class PlyTest : public ::testing::Test {
 protected:
  PlyTest() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("handrig_ply_" + std::to_string(getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~PlyTest() override { fs::remove_all(dir_); }

  fs::path WriteRaw(const std::string& name, const std::string& bytes) {
    std::ofstream(dir_ / name, std::ios::binary | std::ios::trunc) << bytes;
    return dir_ / name;
  }

  fs::path dir_;
};

template <class Fn>
std::string ErrorMessage(Fn fn) {
  try {
    fn();
  } catch (const Error& e) {
    return std::string(e.what()) + " | " + e.why();
  }
  return "";
}

template <class T>
void Put(std::string* out, T value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// Points on the unit sphere (a Fibonacci spiral) with outward normals and colours.
PointCloud SphereCloud(int n) {
  PointCloud cloud;
  for (int i = 0; i < n; ++i) {
    const float z = 1 - (2.0f * i + 1) / n;
    const float r = std::sqrt(1 - z * z);
    const float phi = 2.399963f * i;
    const Eigen::Vector3f p(r * std::cos(phi), r * std::sin(phi), z);
    cloud.positions.push_back(p);
    cloud.normals.push_back(p);
    cloud.colors.push_back(
        {static_cast<uint8_t>(i % 256), 128, static_cast<uint8_t>(255 - i % 256)});
  }
  return cloud;
}

TEST_F(PlyTest, BinaryPointCloudHasStereoFusionLayoutAndRoundTrips) {
  const PointCloud cloud = SphereCloud(100);
  const fs::path path = dir_ / "fused.ply";
  WritePlyPointCloud(path, cloud);
  const std::string expected_header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 100\n"
      "property float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  const std::string bytes = ReadFile(path);
  ASSERT_EQ(bytes.substr(0, expected_header.size()), expected_header);
  ASSERT_EQ(bytes.size(), expected_header.size() + 100 * (6 * 4 + 3));
  // Point 1 starts 27 bytes into the data: its y, then its colour 3 floats + 3 floats later.
  float y1;
  std::memcpy(&y1, bytes.data() + expected_header.size() + 27 + 4, 4);
  EXPECT_EQ(y1, cloud.positions[1].y());
  EXPECT_EQ(static_cast<uint8_t>(bytes[expected_header.size() + 27 + 24]), cloud.colors[1][0]);

  const PointCloud read = ReadPlyPointCloud(path);
  EXPECT_EQ(read.positions, cloud.positions);
  EXPECT_EQ(read.normals, cloud.normals);
  EXPECT_EQ(read.colors, cloud.colors);
}

TEST_F(PlyTest, OptionalAttributesStayOptional) {
  PointCloud cloud;
  cloud.positions = {{1, 2, 3}, {4, 5, 6}};
  WritePlyPointCloud(dir_ / "p.ply", cloud);
  const PointCloud read = ReadPlyPointCloud(dir_ / "p.ply");
  EXPECT_EQ(read.positions, cloud.positions);
  EXPECT_FALSE(read.HasNormals());
  EXPECT_FALSE(read.HasColors());
}

TEST_F(PlyTest, MeshRoundTrip) {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.colors = {{{255, 0, 0}}, {{0, 255, 0}}, {{0, 0, 255}}, {{9, 9, 9}}};
  mesh.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  WritePlyMesh(dir_ / "m.ply", mesh);
  const TriangleMesh read = ReadPlyMesh(dir_ / "m.ply");
  EXPECT_EQ(read.vertices, mesh.vertices);
  EXPECT_TRUE(read.normals.empty());
  EXPECT_EQ(read.colors, mesh.colors);
  EXPECT_EQ(read.faces, mesh.faces);
  EXPECT_TRUE(ReadPlyPointCloud(dir_ / "m.ply").positions == mesh.vertices);
}

TEST_F(PlyTest, ReadsHandWrittenAscii) {
  const fs::path path =
      WriteRaw("a.ply",
               "ply\r\n"
               "format ascii 1.0\r\n"
               "comment written by hand\r\n"
               "element vertex 4\r\n"
               "property double x\r\nproperty double y\r\nproperty double z\r\n"
               "property float nx\r\nproperty float ny\r\nproperty float nz\r\n"
               "property uchar red\r\nproperty uchar green\r\nproperty uchar blue\r\n"
               "element face 1\r\n"
               "property list uchar uint vertex_index\r\n"
               "end_header\r\n"
               "0 0 0 0 0 1 255 0 0\r\n"
               "1.5 0 0 0 0 1 0 255 0\r\n"
               "1.5 2 0 0 0 1 0 0 255\r\n"
               "0 2 -0.25 0 0 1 1 2 3\r\n"
               "4 0 1 2 3\r\n");
  const TriangleMesh mesh = ReadPlyMesh(path);
  ASSERT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(mesh.vertices[1], Eigen::Vector3f(1.5f, 0, 0));
  EXPECT_EQ(mesh.vertices[3], Eigen::Vector3f(0, 2, -0.25f));
  EXPECT_EQ(mesh.normals[2], Eigen::Vector3f(0, 0, 1));
  EXPECT_EQ(mesh.colors[3], (std::array<uint8_t, 3>{1, 2, 3}));
  // The quad becomes a fan of two triangles.
  ASSERT_EQ(mesh.faces.size(), 2u);
  EXPECT_EQ(mesh.faces[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(mesh.faces[1], Eigen::Vector3i(0, 2, 3));
}

TEST_F(PlyTest, SkipsUnknownPropertiesAndElementsBySize) {
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\ncomment extra properties\n"
      "element vertex 2\n"
      "property float x\nproperty float y\nproperty float z\n"
      "property double confidence\n"
      "property list uchar int neighbours\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "property short flags\n"
      "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
      "element face 1\nproperty uchar tag\nproperty list uchar int vertex_indices\n"
      "end_header\n";
  for (int i = 0; i < 2; ++i) {
    for (float c : {1.0f + i, 2.0f + i, 3.0f + i}) Put(&bytes, c);
    Put(&bytes, 0.5 + i);         // confidence
    Put<uint8_t>(&bytes, 1 + i);  // neighbours: 1 or 2 ints
    for (int k = 0; k <= i; ++k) Put<int32_t>(&bytes, 7);
    for (uint8_t c : {10, 20, 30}) Put<uint8_t>(&bytes, c + i);
    Put<int16_t>(&bytes, -5);  // flags
  }
  Put<int32_t>(&bytes, 0);  // edge
  Put<int32_t>(&bytes, 1);
  Put<uint8_t>(&bytes, 42);  // face tag
  Put<uint8_t>(&bytes, 3);
  for (int32_t v : {1, 0, 1}) Put(&bytes, v);
  const TriangleMesh mesh = ReadPlyMesh(WriteRaw("u.ply", bytes));
  ASSERT_EQ(mesh.vertices.size(), 2u);
  EXPECT_EQ(mesh.vertices[1], Eigen::Vector3f(2, 3, 4));
  EXPECT_TRUE(mesh.normals.empty());
  EXPECT_EQ(mesh.colors[0], (std::array<uint8_t, 3>{10, 20, 30}));
  EXPECT_EQ(mesh.colors[1], (std::array<uint8_t, 3>{11, 21, 31}));
  ASSERT_EQ(mesh.faces.size(), 1u);
  EXPECT_EQ(mesh.faces[0], Eigen::Vector3i(1, 0, 1));
}

TEST_F(PlyTest, ReadsBigEndianAndFloatColours) {
  std::string bytes =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\n"
      "property float x\nproperty float y\nproperty float z\n"
      "property float red\nproperty float green\nproperty float blue\nend_header\n";
  for (float v : {1.0f, -2.0f, 0.5f, 1.0f, 0.0f, 0.5f}) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    Put(&bytes, __builtin_bswap32(u));
  }
  const PointCloud cloud = ReadPlyPointCloud(WriteRaw("be.ply", bytes));
  ASSERT_EQ(cloud.size(), 1u);
  EXPECT_EQ(cloud.positions[0], Eigen::Vector3f(1, -2, 0.5f));
  EXPECT_EQ(cloud.colors[0], (std::array<uint8_t, 3>{255, 0, 128}));
}

TEST_F(PlyTest, ErrorsNameTheFile) {
  WritePlyPointCloud(dir_ / "full.ply", SphereCloud(10));
  const std::string bytes = ReadFile(dir_ / "full.ply");
  const fs::path truncated = WriteRaw("truncated.ply", bytes.substr(0, bytes.size() - 1));
  EXPECT_NE(ErrorMessage([&] { ReadPlyPointCloud(truncated); }).find("truncated.ply"),
            std::string::npos);
  const fs::path no_header = WriteRaw("noheader.ply", bytes.substr(0, 40));
  EXPECT_NE(ErrorMessage([&] { ReadPlyPointCloud(no_header); }).find("noheader.ply"),
            std::string::npos);
  const fs::path not_ply = WriteRaw("notply.ply", "hello\n");
  EXPECT_NE(ErrorMessage([&] { ReadPlyPointCloud(not_ply); }).find("notply.ply"),
            std::string::npos);
  const fs::path bad_face =
      WriteRaw("badface.ply",
               "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
               "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
               "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  EXPECT_NE(ErrorMessage([&] { ReadPlyMesh(bad_face); }).find("badface.ply"), std::string::npos);
  const fs::path bad_number =
      WriteRaw("badnumber.ply",
               "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
               "property float z\nend_header\n0 zero 0\n");
  EXPECT_NE(ErrorMessage([&] { ReadPlyPointCloud(bad_number); }).find("badnumber.ply"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] { ReadPlyPointCloud(dir_ / "missing.ply"); }).find("missing.ply"),
            std::string::npos);
}

TEST_F(PlyTest, ReadsColmapVisibilityFile) {
  // Three points seen by images {0, 2}, {} and {1, 2, 5}.
  std::string bytes;
  Put<uint64_t>(&bytes, 3);
  Put<uint32_t>(&bytes, 2);
  for (uint32_t i : {0, 2}) Put(&bytes, i);
  Put<uint32_t>(&bytes, 0);
  Put<uint32_t>(&bytes, 3);
  for (uint32_t i : {1, 2, 5}) Put(&bytes, i);
  const fs::path path = WriteRaw("fused.ply.vis", bytes);
  const std::vector<std::vector<uint32_t>> expected = {{0, 2}, {}, {1, 2, 5}};
  EXPECT_EQ(ReadPointVisibility(path), expected);

  WritePointVisibility(dir_ / "ours.vis", expected);
  EXPECT_EQ(ReadFile(dir_ / "ours.vis"), bytes);

  const fs::path truncated = WriteRaw("short.vis", bytes.substr(0, bytes.size() - 2));
  EXPECT_NE(ErrorMessage([&] { ReadPointVisibility(truncated); }).find("short.vis"),
            std::string::npos);
  std::string huge = bytes;
  const uint64_t n = uint64_t{1} << 62;
  std::memcpy(huge.data(), &n, 8);
  const fs::path garbled = WriteRaw("huge.vis", huge);
  EXPECT_NE(ErrorMessage([&] { ReadPointVisibility(garbled); }).find("huge.vis"),
            std::string::npos);
}

// ---- against the real COLMAP 3.8 ----

// COLMAP's poisson_mesher reads our cloud (it needs the normals) and writes a mesh we read back.
TEST_F(PlyTest, ColmapPoissonMesherReadsOurCloudAndWeReadItsMesh) {
  if (!ProgramExists("colmap")) GTEST_SKIP() << "colmap is not on PATH";
  WritePlyPointCloud(dir_ / "sphere.ply", SphereCloud(2000));
  const fs::path log = dir_ / "colmap.log";
  RequireSuccess(RunProcess({"colmap", "poisson_mesher", "--input_path", dir_ / "sphere.ply",
                             "--output_path", dir_ / "mesh.ply", "--PoissonMeshing.depth", "6",
                             "--PoissonMeshing.trim", "0", "--PoissonMeshing.num_threads", "1"},
                            log),
                 "colmap poisson_mesher", "", log);
  const TriangleMesh mesh = ReadPlyMesh(dir_ / "mesh.ply");
  ASSERT_GT(mesh.vertices.size(), 100u);
  ASSERT_GT(mesh.faces.size(), 200u);
  for (const Eigen::Vector3f& v : mesh.vertices) EXPECT_NEAR(v.norm(), 1.0f, 0.05f);
}

// COLMAP's model_converter writes a model's points as PLY; we read its positions and colours.
TEST_F(PlyTest, ReadsColmapModelConverterPly) {
  if (!ProgramExists("colmap")) GTEST_SKIP() << "colmap is not on PATH";
  SparseModel model;
  model.cameras[1] = {1, CameraModel::kSimplePinhole, 640, 480, {500, 320, 240}};
  Image im;
  im.id = 1;
  im.camera_id = 1;
  im.name = "a.jpg";
  model.images[1] = im;
  for (uint64_t id = 1; id <= 5; ++id)
    model.points[id] = {id,
                        Eigen::Vector3d(0.5 * id, -1.0 * id, 2.25),
                        {static_cast<uint8_t>(id), 2, 200},
                        0.5,
                        {}};
  WriteSparseModelBinary(dir_ / "model", model);
  const fs::path log = dir_ / "colmap.log";
  RequireSuccess(RunProcess({"colmap", "model_converter", "--input_path", dir_ / "model",
                             "--output_path", dir_ / "points.ply", "--output_type", "PLY"},
                            log),
                 "colmap model_converter", "", log);
  const PointCloud cloud = ReadPlyPointCloud(dir_ / "points.ply");
  ASSERT_EQ(cloud.size(), 5u);
  std::vector<Eigen::Vector3f> expected;
  for (const auto& [id, p] : model.points) expected.push_back(p.xyz.cast<float>());
  for (const auto& [id, p] : model.points) {
    const auto it = std::find(cloud.positions.begin(), cloud.positions.end(), expected[id - 1]);
    ASSERT_NE(it, cloud.positions.end()) << "point " << id;
    ASSERT_TRUE(cloud.HasColors());
    EXPECT_EQ(cloud.colors[it - cloud.positions.begin()], p.rgb);
  }
}

}  // namespace
}  // namespace handrig
