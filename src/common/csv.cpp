#include "sa_rl/common/csv.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "sa_rl/common/error.h"

namespace sa_rl {
namespace {

bool parse_row(const std::string& line, std::vector<float>& out) {
  out.clear();
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    size_t used = 0;
    try {
      const float v = std::stof(cell, &used);
      while (used < cell.size() && std::isspace(static_cast<unsigned char>(cell[used]))) ++used;
      if (used != cell.size()) return false;
      out.push_back(v);
    } catch (const std::exception&) {
      return false;
    }
  }
  return true;
}

}  // namespace

Matrix read_csv_matrix(const std::string& path, int columns) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::vector<std::vector<float>> rows;
  std::string line;
  std::vector<float> values;
  int line_number = 0;
  bool first = true;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    if (!parse_row(line, values)) {
      if (first) {
        first = false;  // a header
        continue;
      }
      throw InputError(path + ": line " + std::to_string(line_number) + ": not a list of numbers");
    }
    first = false;
    for (float v : values) {
      if (!std::isfinite(v)) {
        throw InputError(path + ": line " + std::to_string(line_number) + ": non-finite value");
      }
    }
    const int expected = columns >= 0 ? columns
                                      : (rows.empty() ? static_cast<int>(values.size())
                                                      : static_cast<int>(rows[0].size()));
    if (static_cast<int>(values.size()) != expected) {
      throw InputError(path + ": line " + std::to_string(line_number) + ": expected " +
                       std::to_string(expected) + " values, got " + std::to_string(values.size()));
    }
    rows.push_back(values);
  }
  if (rows.empty()) throw InputError(path + ": no rows of numbers");
  Matrix m(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows[0].size()));
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < rows[r].size(); ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = rows[r][c];
  }
  return m;
}

}  // namespace sa_rl
