#include "sa_rl/nn/recurrent_network.h"

#include <stdexcept>
#include <string>

#include "sa_rl/common/error.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::nn {
namespace {

// A single dense layer without activation: how the embedding and the output are made.
template <typename T>
bool is_one_linear_layer(const BasicNetwork<T>& n) {
  return n.layers().size() == 1 && n.layers()[0].type == LayerType::kDense &&
         n.layers()[0].activation == Activation::kIdentity;
}

}  // namespace

template <typename T>
void BasicRecurrentNetwork<T>::Gradients::zero() {
  for (std::vector<T>* g : {&embedding, &lstm, &output}) std::fill(g->begin(), g->end(), T(0));
}

template <typename T>
BasicRecurrentNetwork<T>::BasicRecurrentNetwork(int input_size, int embedding_size,
                                                int hidden_size, int output_size)
    : embedding_(input_size), lstm_(embedding_size, hidden_size), output_(hidden_size) {
  if (input_size < 1 || output_size < 1)
    throw std::invalid_argument("recurrent network: sizes must be >= 1");
  embedding_.dense(embedding_size, Activation::kIdentity);
  output_.dense(output_size, Activation::kIdentity);
}

template <typename T>
BasicRecurrentNetwork<T>::BasicRecurrentNetwork(BasicNetwork<T> embedding, BasicLstm<T> lstm,
                                                BasicNetwork<T> output)
    : embedding_(std::move(embedding)), lstm_(std::move(lstm)), output_(std::move(output)) {
  if (!is_one_linear_layer(embedding_) || !is_one_linear_layer(output_))
    throw std::invalid_argument(
        "recurrent network: the embedding and the output must each be one dense layer without "
        "activation");
  if (embedding_.output_size() != lstm_.input_size() ||
      output_.input_size() != lstm_.hidden_size())
    throw std::invalid_argument("recurrent network: embedding " +
                                std::to_string(embedding_.output_size()) + " -> lstm " +
                                std::to_string(lstm_.input_size()) + "x" +
                                std::to_string(lstm_.hidden_size()) + " -> output " +
                                std::to_string(output_.input_size()) + ": the sizes do not chain");
}

template <typename T>
size_t BasicRecurrentNetwork<T>::parameter_count() const {
  return embedding_.layout().total + lstm_.layout().total + output_.layout().total;
}

template <typename T>
typename BasicRecurrentNetwork<T>::Gradients BasicRecurrentNetwork<T>::zero_gradients() const {
  return {std::vector<T>(embedding_.layout().total), std::vector<T>(lstm_.layout().total),
          std::vector<T>(output_.layout().total)};
}

template <typename T>
void BasicRecurrentNetwork<T>::initialize_reference(Rng& rng, double embedding_gain,
                                                    double output_gain) {
  embedding_.initialize_orthogonal(rng, embedding_gain, embedding_gain);
  lstm_.initialize_uniform(rng);
  output_.initialize_orthogonal(rng, output_gain, output_gain);
}

template <typename T>
Var<T> BasicRecurrentNetwork<T>::step(Tape<T>& tape, Var<T> x, LstmVars<T>& state,
                                      Gradients* grads) const {
  const Var<T> e = embedding_.forward(tape, x, grads ? &grads->embedding : nullptr);
  state = lstm_.step(tape, e, state, grads ? &grads->lstm : nullptr);
  return output_.forward(tape, state.h, grads ? &grads->output : nullptr);
}

template <typename T>
Var<T> BasicRecurrentNetwork<T>::run(Tape<T>& tape, Var<T> inputs, int steps, LstmVars<T>& state,
                                     Gradients* grads) const {
  const Eigen::Index batch = state.h.rows();
  if (steps < 1 || inputs.rows() != batch * steps)
    throw std::invalid_argument("recurrent network: " + std::to_string(inputs.rows()) +
                                " stacked inputs for " + std::to_string(steps) + " steps of " +
                                std::to_string(batch) + " rows");
  const Var<T> e = embedding_.forward(tape, inputs, grads ? &grads->embedding : nullptr);
  const LstmWeights<T> w = lstm_.weights(tape, grads ? &grads->lstm : nullptr);
  std::vector<Var<T>> hs;
  hs.reserve(static_cast<size_t>(steps));
  for (int t = 0; t < steps; ++t) {
    state = lstm_.step(tape, steps == 1 ? e : slice_rows(e, t * batch, batch), state, w);
    hs.push_back(state.h);
  }
  return output_.forward(tape, steps == 1 ? hs.front() : concat_rows(hs),
                         grads ? &grads->output : nullptr);
}

template <typename T>
MatrixT<T> BasicRecurrentNetwork<T>::predict_step(const MatrixT<T>& x, LstmState<T>& state) const {
  return output_.predict(lstm_.predict_step(embedding_.predict(x), state));
}

template class BasicRecurrentNetwork<float>;
template class BasicRecurrentNetwork<double>;

nlohmann::json recurrent_network_to_json(const RecurrentNetwork& network) {
  return {{"type", "recurrent"},
          {"embedding", network_to_json(NetworkFile{network.embedding(), {}, {}, {}, {}})},
          {"lstm", lstm_to_json(network.lstm())},
          {"output", network_to_json(NetworkFile{network.output(), {}, {}, {}, {}})}};
}

RecurrentNetwork recurrent_network_from_json(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("type") || j.at("type") != "recurrent")
    throw InputError("recurrent network: expected an object with \"type\": \"recurrent\"");
  auto part = [&](const char* name) -> const nlohmann::json& {
    if (!j.contains(name)) throw InputError(std::string("recurrent network: no \"") + name + "\"");
    return j.at(name);
  };
  Network embedding, output;
  Lstm lstm;
  try {
    embedding = network_from_json(part("embedding")).network;
  } catch (const InputError& e) {
    throw InputError(std::string("recurrent network: embedding: ") + e.what());
  }
  lstm = lstm_from_json(part("lstm"));
  try {
    output = network_from_json(part("output")).network;
  } catch (const InputError& e) {
    throw InputError(std::string("recurrent network: output: ") + e.what());
  }
  try {
    return RecurrentNetwork(std::move(embedding), std::move(lstm), std::move(output));
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
}

}  // namespace sa_rl::nn
