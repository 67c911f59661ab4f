#pragma once
// 64-bit FNV-1a hashing for fingerprints and duplicate detection (not cryptographic).
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace handrig {

class Hasher {
 public:
  Hasher& Add(std::string_view bytes);
  Hasher& Add(const void* data, size_t size);
  uint64_t value() const { return state_; }
  std::string hex() const;  // 16 lowercase hex digits

 private:
  uint64_t state_ = 14695981039346656037ull;
};

// Hash of a file's bytes; throws Error when it cannot be read.
std::string HashFileHex(const std::filesystem::path& path);

}  // namespace handrig
