#include "handrig/core/hash.h"

#include <cstdio>
#include <fstream>
#include <vector>

#include "handrig/core/error.h"

namespace handrig {

Hasher& Hasher::Add(const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    state_ ^= p[i];
    state_ *= 1099511628211ull;
  }
  return *this;
}

Hasher& Hasher::Add(std::string_view bytes) {
  Add(bytes.data(), bytes.size());
  // Separate consecutive strings so ("ab","c") and ("a","bc") differ.
  const unsigned char sep = 0xff;
  return Add(&sep, 1);
}

std::string Hasher::hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(state_));
  return buf;
}

std::string HashFileHex(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path.string(), "the file cannot be opened");
  Hasher h;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.Add(buf.data(), static_cast<size_t>(in.gcount()));
  }
  return h.hex();
}

}  // namespace handrig
