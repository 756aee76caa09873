#pragma once

// An LSTM layer (the recurrent core of the ATLA reference's LSTM policies, atla_reference.md):
// per step, with x the input and (h, c) the state, gates = x W_ih^T + h W_hh^T + b split into
// input i, forget f, cell g, output o (PyTorch's order), i, f, o = sigmoid, g = tanh,
// c' = f * c + i * g, h' = o * tanh(c'). One bias (PyTorch's b_ih + b_hh). The parameters are
// one flat vector with a named layout, as a network's. On a tape a sequence is unrolled step by
// step, so backward is back-propagation through time over the steps recorded; predict_step is
// the tape-free step an actor takes per env step. A row whose episode ended starts again from
// the zero state (reset). No ROS.

#include <nlohmann/json.hpp>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::nn {

template <typename T>
struct LstmState {
  MatrixT<T> h, c;  // batch x hidden
  static LstmState zeros(Eigen::Index batch, int hidden) {
    return {MatrixT<T>::Zero(batch, hidden), MatrixT<T>::Zero(batch, hidden)};
  }
  // Rows where `reset` is nonzero back to the zero state (an episode ended there).
  void reset_rows(const std::vector<uint8_t>& reset);
};

template <typename T>
struct LstmVars {
  Var<T> h, c;
};

// An LSTM's parameters as leaves of one tape: made once per tape and shared by its steps, so
// that every step's weight gradients add into the same leaves.
template <typename T>
struct LstmWeights {
  Var<T> w_ih, w_hh, bias;
};

template <typename T>
class BasicLstm {
 public:
  BasicLstm() = default;
  // Throws std::invalid_argument for sizes < 1.
  BasicLstm(int input_size, int hidden_size);

  int input_size() const { return input_; }
  int hidden_size() const { return hidden_; }
  const ParameterLayout& layout() const { return layout_; }
  std::vector<T>& parameters() { return params_; }
  const std::vector<T>& parameters() const { return params_; }
  void set_parameters(const std::vector<T>& params);

  // PyTorch's default: every parameter uniform in +-1/sqrt(hidden).
  void initialize_uniform(Rng& rng);

  // One step on the tape: the next state from x (batch x input) and `state`. With `grad` (sized
  // layout().total) backward adds the parameter gradients into it.
  LstmVars<T> step(Tape<T>& tape, Var<T> x, const LstmVars<T>& state,
                   std::vector<T>* grad = nullptr) const;
  // The parameters as leaves of `tape` (gradients into `grad` if given), and a step with them.
  LstmWeights<T> weights(Tape<T>& tape, std::vector<T>* grad = nullptr) const;
  LstmVars<T> step(Tape<T>& tape, Var<T> x, const LstmVars<T>& state,
                   const LstmWeights<T>& weights) const;
  // The sequence xs[0], xs[1], ... from `initial`, each state reset where resets[t] says (before
  // step t; empty: none): the hidden outputs h_1, h_2, ... (BPTT through all of them).
  std::vector<Var<T>> unroll(Tape<T>& tape, const std::vector<MatrixT<T>>& xs,
                             const LstmState<T>& initial,
                             const std::vector<std::vector<uint8_t>>& resets = {},
                             std::vector<T>* grad = nullptr, LstmState<T>* final = nullptr) const;
  // One step without a tape (an actor's), updating `state` in place; returns the new h.
  const MatrixT<T>& predict_step(const MatrixT<T>& x, LstmState<T>& state) const;

  template <typename U>
  BasicLstm<U> cast() const {
    BasicLstm<U> out(input_, hidden_);
    std::vector<U> p(params_.begin(), params_.end());
    out.set_parameters(p);
    return out;
  }

 private:
  // The weights and bias as matrices over params_.
  Eigen::Map<const MatrixT<T>> w_ih() const;
  Eigen::Map<const MatrixT<T>> w_hh() const;
  Eigen::Map<const MatrixT<T>> bias() const;

  int input_ = 0, hidden_ = 0;
  ParameterLayout layout_;
  std::vector<T> params_;
};

using Lstm = BasicLstm<float>;

// {"type": "lstm", "input": N, "hidden": H, "parameters": {name: [values]}}; the reader checks
// every size and throws InputError naming what is wrong.
nlohmann::json lstm_to_json(const Lstm& lstm);
Lstm lstm_from_json(const nlohmann::json& json);

}  // namespace sa_rl::nn
