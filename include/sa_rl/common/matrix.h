#pragma once

// The project's dense matrices (row-major: a batch is one row per sample) and the helpers every
// layer above shares.

#include <Eigen/Core>
#include <vector>

namespace sa_rl {

template <typename T>
using MatrixT = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Matrix = MatrixT<float>;
using MatrixD = MatrixT<double>;

// Per row, the column of its largest value (the first on ties): greedy actions of Q values.
template <typename Derived>
std::vector<int> argmax_rows(const Eigen::MatrixBase<Derived>& m) {
  std::vector<int> out(static_cast<size_t>(m.rows()));
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    Eigen::Index best;
    m.row(i).maxCoeff(&best);
    out[static_cast<size_t>(i)] = static_cast<int>(best);
  }
  return out;
}

// The matrices `member` of every part stacked by rows, the parts in order (batches of several
// actors into one).
template <typename Part>
Matrix stack_rows(const std::vector<Part>& parts, Matrix Part::*member) {
  Eigen::Index rows = 0;
  for (const Part& p : parts) rows += (p.*member).rows();
  Matrix m(rows, parts.empty() ? 0 : (parts.front().*member).cols());
  Eigen::Index r = 0;
  for (const Part& p : parts) {
    m.middleRows(r, (p.*member).rows()) = p.*member;
    r += (p.*member).rows();
  }
  return m;
}

}  // namespace sa_rl
