#include "sa_rl/common/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "sa_rl/common/error.h"

namespace sa_rl {

void write_file_atomically(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
  }
  const bool written = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  // fsync before rename: otherwise a power loss can leave the new name pointing at no data.
  const bool flushed = std::fflush(f) == 0 && ::fsync(fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!written || !flushed || !closed) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + reason);
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

namespace {

void sync_directory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

void replace_directory_atomically(const std::string& dir,
                                  const std::function<void(const std::string& staging)>& write) {
  namespace fs = std::filesystem;
  static std::atomic<unsigned> counter{0};
  const fs::path target = fs::path(dir).lexically_normal();
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw std::runtime_error("cannot create " + parent.string() + ": " + ec.message());
  const std::string staging =
      (parent / ("." + target.filename().string() + ".staging." + std::to_string(::getpid()) + "." +
                 std::to_string(counter++)))
          .string();
  fs::remove_all(staging, ec);
  if (!fs::create_directory(staging, ec) || ec)
    throw std::runtime_error("cannot create " + staging + ": " + ec.message());
  try {
    write(staging);
    sync_directory(staging);
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
  const bool existed = fs::exists(target, ec);
  // Entries of dir the writer did not write (a bag being recorded, snapshots) stay: files are
  // hard-linked into the new version (an open file keeps being written, no moment without its
  // name), directories moved; what appears meanwhile is moved over after the exchange.
  if (existed) {
    for (const auto& entry : fs::directory_iterator(target, ec)) {
      const fs::path into = fs::path(staging) / entry.path().filename();
      if (fs::exists(into)) continue;
      if (entry.is_directory())
        fs::rename(entry.path(), into, ec);
      else
        ::link(entry.path().c_str(), into.c_str());
    }
  }
  const int rc =
      existed ? ::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE)
              : ::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, target.c_str(), RENAME_NOREPLACE);
  if (rc != 0 && existed && (errno == EINVAL || errno == ENOSYS)) {
    // A file system without RENAME_EXCHANGE: two renames, with a moment without `dir`.
    const std::string old = staging + ".old";
    if (::rename(target.c_str(), old.c_str()) == 0) {
      if (::rename(staging.c_str(), target.c_str()) == 0) {
        fs::remove_all(old, ec);
        sync_directory(parent.string());
        return;
      }
      ::rename(old.c_str(), target.c_str());
    }
  }
  if (rc != 0) {
    const std::string reason = std::strerror(errno);
    fs::remove_all(staging, ec);
    throw std::runtime_error("cannot move " + staging + " to " + target.string() + ": " + reason);
  }
  sync_directory(parent.string());
  if (existed) {
    // The previous version, now under the staging name.
    for (const auto& entry : fs::directory_iterator(staging, ec)) {
      const fs::path into = target / entry.path().filename();
      if (!fs::exists(into)) fs::rename(entry.path(), into, ec);
    }
    fs::remove_all(staging, ec);
  }
}

PinnedDirectory::PinnedDirectory(const std::string& dir) : dir_(dir) {
  fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd_ < 0) throw InputError(dir + ": cannot open the directory: " + std::strerror(errno));
}

PinnedDirectory::~PinnedDirectory() {
  if (fd_ >= 0) ::close(fd_);
}

std::string PinnedDirectory::path(const std::string& name) const {
  return "/proc/self/fd/" + std::to_string(fd_) + "/" + name;
}

bool PinnedDirectory::replaced() const {
  struct stat pinned {
  }, now{};
  if (::fstat(fd_, &pinned) != 0 || pinned.st_nlink == 0) return true;
  // Swapped out but not yet removed: the path names another directory now.
  return ::stat(dir_.c_str(), &now) != 0 || now.st_ino != pinned.st_ino ||
         now.st_dev != pinned.st_dev;
}

bool PinnedDirectory::exists(const std::string& name) const {
  struct stat st {};
  return ::fstatat(fd_, name.c_str(), &st, 0) == 0;
}

}  // namespace sa_rl
