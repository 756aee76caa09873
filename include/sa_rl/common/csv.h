#pragma once

#include <string>

#include "sa_rl/common/matrix.h"

namespace sa_rl {

// Reads a CSV of numbers, one row per line; blank lines and lines starting with '#' are skipped,
// and so is a first line that is not numeric (a header). Every row must have `columns` values
// (any number if columns < 0). Throws InputError naming the file and line.
Matrix read_csv_matrix(const std::string& path, int columns);

}  // namespace sa_rl
