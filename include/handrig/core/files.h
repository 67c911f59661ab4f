#pragma once
// File helpers: atomic writes (temp file + rename) and JSON files.
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace handrig {

// Writes `bytes` to `path` so that a crash leaves either the old or the new file, never a part.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes);
// The same for the concatenation of `parts` (a header and a large buffer without copying them
// into one string).
void WriteFileAtomic(const std::filesystem::path& path,
                     std::initializer_list<std::string_view> parts);
std::string ReadFile(const std::filesystem::path& path);  // throws Error when unreadable
// Opens `path` for binary reading at its start; *size gets its length in bytes (-1 when it is
// not a regular file, e.g. a pipe). Throws Error when it cannot be opened.
std::ifstream OpenBinary(const std::filesystem::path& path, std::streamoff* size);

void WriteJson(const std::filesystem::path& path, const nlohmann::json& json);  // atomic, indented
nlohmann::json ReadJson(const std::filesystem::path& path);  // throws Error naming the file

}  // namespace handrig
