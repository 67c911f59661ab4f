#include "handrig/core/files.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "handrig/core/error.h"

namespace handrig {

void WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes) {
  WriteFileAtomic(path, {std::string_view(bytes)});
}

void WriteFileAtomic(const std::filesystem::path& path,
                     std::initializer_list<std::string_view> parts, FileSync sync) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const auto tmp = path.string() + ".tmp" + std::to_string(getpid());
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error("cannot write " + path.string(), std::strerror(errno));
  for (const std::string_view bytes : parts) {
    size_t written = 0;
    while (written < bytes.size()) {
      const ssize_t n = write(fd, bytes.data() + written, bytes.size() - written);
      if (n < 0) {
        close(fd);
        throw Error("cannot write " + path.string(), std::strerror(errno), "is the disk full?");
      }
      written += static_cast<size_t>(n);
    }
  }
  if (sync == FileSync::kNow) fsync(fd);
  close(fd);
  std::filesystem::rename(tmp, path);
}

void SyncFileSystem(const std::filesystem::path& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error("cannot open " + path.string() + " to flush it", std::strerror(errno));
  const int result = syncfs(fd);
  const int error = errno;
  close(fd);
  if (result != 0)
    throw Error("cannot flush " + path.string() + " to disk", std::strerror(error),
                "is the disk full?");
}

std::ifstream OpenBinary(const std::filesystem::path& path, std::streamoff* size) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error("cannot read " + path.string(), "the file is missing or unreadable");
  *size = in.tellg();
  in.clear();
  in.seekg(0);
  return in;
}

std::string ReadFile(const std::filesystem::path& path) {
  std::streamoff size = 0;
  std::ifstream in = OpenBinary(path, &size);
  if (size < 0) {  // not a regular file: read it as a stream
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  // One read into a buffer of the file's size (a string stream grows its buffer by copying).
  std::string bytes(static_cast<size_t>(size), '\0');
  if (!in.read(bytes.data(), size))
    throw Error("cannot read " + path.string(), "the file ended early or could not be read");
  return bytes;
}

void WriteJson(const std::filesystem::path& path, const nlohmann::json& json) {
  WriteFileAtomic(path, json.dump(2) + "\n");
}

nlohmann::json ReadJson(const std::filesystem::path& path) {
  const std::string text = ReadFile(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error("cannot parse " + path.string(), e.what(),
                "the file is damaged; re-run the stage that writes it");
  }
}

}  // namespace handrig
