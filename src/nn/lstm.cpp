#include "sa_rl/nn/lstm.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "sa_rl/common/error.h"

namespace sa_rl::nn {
namespace {

// sigmoid(z) = (tanh(z / 2) + 1) / 2, for the tape's step and the tape-free one alike.
template <typename T, typename Derived>
MatrixT<T> sigmoid_of(const Eigen::MatrixBase<Derived>& z) {
  return ((z.array() * T(0.5)).tanh() * T(0.5) + T(0.5)).matrix();
}

template <typename T>
MatrixT<T> keep_mask(const std::vector<uint8_t>& reset, Eigen::Index rows) {
  if (static_cast<Eigen::Index>(reset.size()) != rows)
    throw std::invalid_argument("lstm: a reset flag per row expected");
  MatrixT<T> m(rows, 1);
  for (Eigen::Index r = 0; r < rows; ++r) m(r, 0) = reset[static_cast<size_t>(r)] ? T(0) : T(1);
  return m;
}

}  // namespace

template <typename T>
void LstmState<T>::reset_rows(const std::vector<uint8_t>& reset) {
  for (size_t r = 0; r < reset.size() && static_cast<Eigen::Index>(r) < h.rows(); ++r) {
    if (!reset[r]) continue;
    h.row(static_cast<Eigen::Index>(r)).setZero();
    c.row(static_cast<Eigen::Index>(r)).setZero();
  }
}

template <typename T>
BasicLstm<T>::BasicLstm(int input_size, int hidden_size) : input_(input_size), hidden_(hidden_size) {
  if (input_size < 1 || hidden_size < 1)
    throw std::invalid_argument("lstm: input and hidden sizes must be >= 1");
  const int gates = 4 * hidden_size;
  size_t offset = 0;
  for (auto [name, shape] : {std::pair<const char*, std::vector<int>>{"weight_ih", {gates, input_size}},
                             {"weight_hh", {gates, hidden_size}},
                             {"bias", {gates}}}) {
    ParameterTensor t;
    t.name = name;
    t.shape = shape;
    t.offset = offset;
    t.size = 1;
    for (int d : shape) t.size *= static_cast<size_t>(d);
    offset += t.size;
    layout_.tensors.push_back(t);
  }
  layout_.total = offset;
  params_.assign(offset, T(0));
}

template <typename T>
void BasicLstm<T>::set_parameters(const std::vector<T>& params) {
  if (params.size() != layout_.total)
    throw std::invalid_argument("lstm: " + std::to_string(params.size()) + " parameters, expected " +
                                std::to_string(layout_.total));
  params_ = params;
}

template <typename T>
void BasicLstm<T>::initialize_uniform(Rng& rng) {
  const double bound = 1.0 / std::sqrt(static_cast<double>(hidden_));
  for (T& p : params_) p = static_cast<T>(rng.uniform(-bound, bound));
}

template <typename T>
Eigen::Map<const MatrixT<T>> BasicLstm<T>::w_ih() const {
  const ParameterTensor& t = layout_.tensors[0];
  return {params_.data() + t.offset, t.shape[0], t.shape[1]};
}

template <typename T>
Eigen::Map<const MatrixT<T>> BasicLstm<T>::w_hh() const {
  const ParameterTensor& t = layout_.tensors[1];
  return {params_.data() + t.offset, t.shape[0], t.shape[1]};
}

template <typename T>
Eigen::Map<const MatrixT<T>> BasicLstm<T>::bias() const {
  const ParameterTensor& t = layout_.tensors[2];
  return {params_.data() + t.offset, 1, t.shape[0]};
}

template <typename T>
LstmWeights<T> BasicLstm<T>::weights(Tape<T>& tape, std::vector<T>* grad) const {
  if (grad != nullptr && grad->size() != layout_.total)
    throw std::invalid_argument("lstm: gradient buffer has the wrong size");
  auto param = [&](size_t k, Eigen::Index rows, Eigen::Index cols) {
    const ParameterTensor& t = layout_.tensors[k];
    return tape.parameter(params_.data() + t.offset, rows, cols,
                          grad != nullptr ? grad->data() + t.offset : nullptr);
  };
  const Eigen::Index g = 4 * hidden_;
  return {param(0, g, input_), param(1, g, hidden_), param(2, 1, g)};
}

template <typename T>
LstmVars<T> BasicLstm<T>::step(Tape<T>& tape, Var<T> x, const LstmVars<T>& state,
                               std::vector<T>* grad) const {
  return step(tape, x, state, weights(tape, grad));
}

template <typename T>
LstmVars<T> BasicLstm<T>::step(Tape<T>& tape, Var<T> x, const LstmVars<T>& state,
                               const LstmWeights<T>& weights) const {
  if (x.cols() != input_)
    throw std::invalid_argument("lstm: input has " + std::to_string(x.cols()) +
                                " columns, expected " + std::to_string(input_));
  const Eigen::Index h = hidden_, g = 4 * hidden_;
  const Var<T> w_ih_var = weights.w_ih, w_hh_var = weights.w_hh, bias_var = weights.bias;
  // One fused operation (a dozen small ones on the tape before: their bookkeeping, not the
  // arithmetic, was the step's cost). Its value holds, side by side, what its backward needs:
  // [h' | c' | i | f | g | o | tanh(c')], each batch x hidden; h' and c' are sliced off it.
  const MatrixT<T>& xv = x.value();
  const MatrixT<T>& hv = state.h.value();
  const MatrixT<T>& cv = state.c.value();
  MatrixT<T> gates(xv.rows(), g);
  gates.noalias() = xv * w_ih().transpose();
  gates.noalias() += hv * w_hh().transpose();
  gates.rowwise() += bias().row(0);
  MatrixT<T> out(xv.rows(), 7 * h);
  out.middleCols(2 * h, h) = sigmoid_of<T>(gates.leftCols(h));
  out.middleCols(3 * h, h) = sigmoid_of<T>(gates.middleCols(h, h));
  out.middleCols(4 * h, h) = gates.middleCols(2 * h, h).array().tanh().matrix();
  out.middleCols(5 * h, h) = sigmoid_of<T>(gates.rightCols(h));
  out.middleCols(h, h) = (out.middleCols(3 * h, h).array() * cv.array() +
                          out.middleCols(2 * h, h).array() * out.middleCols(4 * h, h).array())
                             .matrix();
  out.rightCols(h) = out.middleCols(h, h).array().tanh().matrix();
  out.leftCols(h) = (out.middleCols(5 * h, h).array() * out.rightCols(h).array()).matrix();
  const Var<T> hx = state.h, cx = state.c;
  const Var<T> fused = tape.record(
      std::move(out), {x, hx, cx, w_ih_var, w_hh_var, bias_var},
      [x, hx, cx, w_ih_var, w_hh_var, bias_var, h](Tape<T>& tp, const MatrixT<T>& go,
                                                   const MatrixT<T>& v) {
        const auto i = v.middleCols(2 * h, h).array(), f = v.middleCols(3 * h, h).array();
        const auto gc = v.middleCols(4 * h, h).array(), o = v.middleCols(5 * h, h).array();
        const auto tc = v.rightCols(h).array();
        const auto dh = go.leftCols(h).array();
        const MatrixT<T> dc =
            (go.middleCols(h, h).array() + dh * o * (T(1) - tc.square())).matrix();
        MatrixT<T> dz(v.rows(), 4 * h);
        dz.leftCols(h) = (dc.array() * gc * i * (T(1) - i)).matrix();
        dz.middleCols(h, h) = (dc.array() * tp.value(cx).array() * f * (T(1) - f)).matrix();
        dz.middleCols(2 * h, h) = (dc.array() * i * (T(1) - gc.square())).matrix();
        dz.rightCols(h) = (dh * tc * o * (T(1) - o)).matrix();
        if (tp.requires_grad(x)) tp.accumulate(x, dz * tp.value(w_ih_var));
        if (tp.requires_grad(hx)) tp.accumulate(hx, dz * tp.value(w_hh_var));
        if (tp.requires_grad(cx)) tp.accumulate(cx, (dc.array() * f).matrix());
        if (tp.requires_grad(w_ih_var)) tp.accumulate(w_ih_var, dz.transpose() * tp.value(x));
        if (tp.requires_grad(w_hh_var)) tp.accumulate(w_hh_var, dz.transpose() * tp.value(hx));
        if (tp.requires_grad(bias_var)) tp.accumulate(bias_var, dz.colwise().sum());
      });
  return {slice_cols(fused, 0, h), slice_cols(fused, h, h)};
}

template <typename T>
std::vector<Var<T>> BasicLstm<T>::unroll(Tape<T>& tape, const std::vector<MatrixT<T>>& xs,
                                         const LstmState<T>& initial,
                                         const std::vector<std::vector<uint8_t>>& resets,
                                         std::vector<T>* grad, LstmState<T>* final) const {
  if (!resets.empty() && resets.size() != xs.size())
    throw std::invalid_argument("lstm: one reset vector per step expected");
  LstmVars<T> state{tape.constant(initial.h), tape.constant(initial.c)};
  std::vector<Var<T>> out;
  out.reserve(xs.size());
  for (size_t t = 0; t < xs.size(); ++t) {
    if (!resets.empty()) {
      const Var<T> keep = tape.constant(keep_mask<T>(resets[t], xs[t].rows()));
      state = {state.h * keep, state.c * keep};
    }
    state = step(tape, tape.constant(xs[t]), state, grad);
    out.push_back(state.h);
  }
  if (final != nullptr) *final = {state.h.value(), state.c.value()};
  return out;
}

template <typename T>
const MatrixT<T>& BasicLstm<T>::predict_step(const MatrixT<T>& x, LstmState<T>& state) const {
  if (x.cols() != input_ || state.h.rows() != x.rows() || state.h.cols() != hidden_ ||
      state.c.rows() != x.rows() || state.c.cols() != hidden_)
    throw std::invalid_argument("lstm: input or state of the wrong shape");
  const Eigen::Index h = hidden_;
  MatrixT<T> gates = x * w_ih().transpose() + state.h * w_hh().transpose();
  gates.rowwise() += bias().row(0);
  const MatrixT<T> i = sigmoid_of<T>(gates.leftCols(h));
  const MatrixT<T> f = sigmoid_of<T>(gates.middleCols(h, h));
  const MatrixT<T> cell = gates.middleCols(2 * h, h).array().tanh().matrix();
  const MatrixT<T> o = sigmoid_of<T>(gates.rightCols(h));
  state.c = (f.array() * state.c.array() + i.array() * cell.array()).matrix();
  state.h = (o.array() * state.c.array().tanh()).matrix();
  return state.h;
}

template struct LstmState<float>;
template struct LstmState<double>;
template class BasicLstm<float>;
template class BasicLstm<double>;

nlohmann::json lstm_to_json(const Lstm& lstm) {
  nlohmann::json params = nlohmann::json::object();
  for (const ParameterTensor& t : lstm.layout().tensors)
    params[t.name] = std::vector<float>(lstm.parameters().begin() + static_cast<long>(t.offset),
                                        lstm.parameters().begin() + static_cast<long>(t.offset + t.size));
  return {{"type", "lstm"},
          {"input", lstm.input_size()},
          {"hidden", lstm.hidden_size()},
          {"parameters", params}};
}

Lstm lstm_from_json(const nlohmann::json& j) {
  try {
    if (j.at("type").get<std::string>() != "lstm")
      throw InputError("lstm: type '" + j.at("type").get<std::string>() + "', expected lstm");
    const int input = j.at("input").get<int>(), hidden = j.at("hidden").get<int>();
    if (input < 1 || hidden < 1 || input > (1 << 16) || hidden > (1 << 14))
      throw InputError("lstm: input " + std::to_string(input) + " / hidden " +
                       std::to_string(hidden) + " out of range");
    Lstm lstm(input, hidden);
    std::vector<float> params(lstm.layout().total);
    for (const ParameterTensor& t : lstm.layout().tensors) {
      const std::vector<float> v = j.at("parameters").at(t.name).get<std::vector<float>>();
      if (v.size() != t.size)
        throw InputError("lstm: " + t.name + " has " + std::to_string(v.size()) +
                         " values, expected " + std::to_string(t.size));
      for (float x : v)
        if (!std::isfinite(x)) throw InputError("lstm: " + t.name + " has a non-finite value");
      std::copy(v.begin(), v.end(), params.begin() + static_cast<long>(t.offset));
    }
    lstm.set_parameters(params);
    return lstm;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("lstm: ") + e.what());
  }
}

}  // namespace sa_rl::nn
