#pragma once

#include <string>

namespace sa_rl {

// Writes `content` to `path` through a temporary file in the same directory and a rename, so a
// reader (or a crash) never sees a partial file. Throws std::runtime_error on I/O failure.
void write_file_atomically(const std::string& path, const std::string& content);

// Reads a whole file; throws InputError naming the path if it cannot be read.
std::string read_file(const std::string& path);

}  // namespace sa_rl
