#pragma once
// File helpers: atomic writes (temp file + rename) and JSON files.
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace handrig {

// kNow: the file is on disk when the write returns (fsync). kLater: it is on its way; the caller
// makes it durable, e.g. a stage's outputs, which the driver syncs once before it moves them into
// the workspace (SyncFileSystem). An fsync per file costs about 0.02 s per 20 MB here.
enum class FileSync { kNow, kLater };

// Writes `bytes` to `path` so that a crash leaves either the old or the new file, never a part.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes);
// The same for the concatenation of `parts` (a header and a large buffer without copying them
// into one string).
void WriteFileAtomic(const std::filesystem::path& path,
                     std::initializer_list<std::string_view> parts, FileSync sync = FileSync::kNow);
// Flushes every written file of the file system that holds `path` to disk (syncfs). Throws Error
// when the flush fails (e.g. the disk is full).
void SyncFileSystem(const std::filesystem::path& path);
std::string ReadFile(const std::filesystem::path& path);  // throws Error when unreadable
// Opens `path` for binary reading at its start; *size gets its length in bytes (-1 when it is
// not a regular file, e.g. a pipe). Throws Error when it cannot be opened.
std::ifstream OpenBinary(const std::filesystem::path& path, std::streamoff* size);

void WriteJson(const std::filesystem::path& path, const nlohmann::json& json);  // atomic, indented
nlohmann::json ReadJson(const std::filesystem::path& path);  // throws Error naming the file

}  // namespace handrig
