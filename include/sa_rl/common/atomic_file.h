#pragma once

#include <functional>
#include <string>

namespace sa_rl {

// Writes `content` to `path` through a temporary file in the same directory and a rename, so a
// reader (or a crash) never sees a partial file. Throws std::runtime_error on I/O failure.
void write_file_atomically(const std::string& path, const std::string& content);

// Reads a whole file; throws InputError naming the path if it cannot be read.
std::string read_file(const std::string& path);

// Replaces the directory `dir` as one unit: `write` fills a fresh sibling directory, which then
// takes dir's place in one atomic exchange (renameat2 RENAME_EXCHANGE; a plain rename if dir
// did not exist) before the old contents are removed. A reader that pins dir (PinnedDirectory)
// sees every file of one version or of the other, never a mix; a crash leaves the old one.
// Entries of dir that `write` did not write (a bag being recorded there, snapshots) are kept.
// Throws std::runtime_error on I/O failure (dir is then untouched).
void replace_directory_atomically(const std::string& dir,
                                  const std::function<void(const std::string& staging)>& write);

// Holds a directory open so that files read through path() all come from the directory as it
// was when pinned, even if replace_directory_atomically swaps it meanwhile.
class PinnedDirectory {
 public:
  explicit PinnedDirectory(const std::string& dir);  // throws InputError if it cannot be opened
  ~PinnedDirectory();
  PinnedDirectory(const PinnedDirectory&) = delete;
  PinnedDirectory& operator=(const PinnedDirectory&) = delete;
  std::string path(const std::string& name) const;  // the pinned directory's file `name`
  bool replaced() const;  // the pinned directory was swapped out and removed since
  bool exists(const std::string& name) const;

 private:
  std::string dir_;
  int fd_ = -1;
};

}  // namespace sa_rl
