#pragma once
// PLY point clouds and triangle meshes, and COLMAP's fused.ply.vis visibility file.
//
// Coordinates are whatever frame and units the producer used (COLMAP's fused.ply: world frame of
// the sparse model, model units). Normals are unit vectors in the same frame. Colours are 8-bit
// RGB (sRGB as in the photos).
//
// Reading accepts ascii, binary_little_endian and binary_big_endian files. Vertex properties
// x y z (required), nx ny nz and red green blue (each triple optional) may have any PLY scalar
// type; float colours are taken as 0..1 and scaled to 0..255. Unknown properties and elements are
// skipped by their size. Faces are the list property `vertex_indices` (or `vertex_index`) of
// element `face`; polygons with more than 3 corners are split into a triangle fan. Writing produces
// binary_little_endian with float x y z, float nx ny nz, uchar red green blue (each only when
// present) — for a cloud with normals and colours that is exactly the layout of COLMAP's
// stereo_fusion — and faces as `property list uchar int vertex_indices`.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace handrig {

struct PointCloud {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;        // empty or positions.size()
  std::vector<std::array<uint8_t, 3>> colors;  // empty or positions.size(); RGB

  size_t size() const { return positions.size(); }
  bool HasNormals() const { return !normals.empty(); }
  bool HasColors() const { return !colors.empty(); }
};

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> normals;        // per vertex; empty or vertices.size()
  std::vector<std::array<uint8_t, 3>> colors;  // per vertex; empty or vertices.size(); RGB
  std::vector<Eigen::Vector3i> faces;  // vertex indices, counter-clockwise seen from outside
};

// Both throw Error naming the file when it is missing, truncated or malformed, or when a face
// refers to a vertex that does not exist. ReadPlyPointCloud ignores faces.
PointCloud ReadPlyPointCloud(const std::filesystem::path& path);
TriangleMesh ReadPlyMesh(const std::filesystem::path& path);

// Atomic (temp file + rename). HR_CHECK that normals/colours are empty or of matching size.
void WritePlyPointCloud(const std::filesystem::path& path, const PointCloud& cloud);
void WritePlyMesh(const std::filesystem::path& path, const TriangleMesh& mesh);

// COLMAP's fused.ply.vis: for each point of fused.ply (same order), the indices of the images
// that see it (indices into the dense workspace's image list, as COLMAP's fusion numbers them).
// Binary little-endian: uint64 num_points, then per point uint32 n and n uint32 image indices.
std::vector<std::vector<uint32_t>> ReadPointVisibility(const std::filesystem::path& path);
void WritePointVisibility(const std::filesystem::path& path,
                          const std::vector<std::vector<uint32_t>>& visibility);

}  // namespace handrig
