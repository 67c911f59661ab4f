#pragma once
// File helpers: atomic writes (temp file + rename) and JSON files.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace handrig {

// Writes `bytes` to `path` so that a crash leaves either the old or the new file, never a part.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes);
std::string ReadFile(const std::filesystem::path& path);  // throws Error when unreadable

void WriteJson(const std::filesystem::path& path, const nlohmann::json& json);  // atomic, indented
nlohmann::json ReadJson(const std::filesystem::path& path);  // throws Error naming the file

}  // namespace handrig
