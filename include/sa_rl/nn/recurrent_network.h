#pragma once

// The recurrent network of the ATLA reference's LSTM policies and values (CtsLSTMPolicy,
// ValueLSTMNet; atla_reference.md section 1): a linear embedding of the observation (no
// activation), one LSTM layer, a linear output. The same three parts serve as a Gaussian
// policy's mean (output = actions) and as a value (output = 1). A step takes the observation and
// the state the network had after the previous step; a sequence is its steps in turn. No ROS.

#include <nlohmann/json.hpp>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/lstm.h"
#include "sa_rl/nn/network.h"

namespace sa_rl::nn {

template <typename T>
class BasicRecurrentNetwork {
 public:
  // Parameter gradients of the three parts, each sized as its parameters.
  struct Gradients {
    std::vector<T> embedding, lstm, output;
    void zero();
  };

  BasicRecurrentNetwork() = default;
  // Throws std::invalid_argument for sizes < 1.
  BasicRecurrentNetwork(int input_size, int embedding_size, int hidden_size, int output_size);
  // From its parts; throws std::invalid_argument if their sizes do not chain.
  BasicRecurrentNetwork(BasicNetwork<T> embedding, BasicLstm<T> lstm, BasicNetwork<T> output);

  int input_size() const { return embedding_.input_size(); }
  int hidden_size() const { return lstm_.hidden_size(); }
  int output_size() const { return output_.output_size(); }
  const BasicNetwork<T>& embedding() const { return embedding_; }
  const BasicLstm<T>& lstm() const { return lstm_; }
  const BasicNetwork<T>& output() const { return output_; }
  BasicNetwork<T>& embedding() { return embedding_; }
  BasicLstm<T>& lstm() { return lstm_; }
  BasicNetwork<T>& output() { return output_; }
  size_t parameter_count() const;
  Gradients zero_gradients() const;

  // The reference's initialization: orthogonal embedding with gain `embedding_gain` (0.01) and
  // output with `output_gain` (1), zero biases; the LSTM PyTorch's default.
  void initialize_reference(Rng& rng, double embedding_gain = 0.01, double output_gain = 1.0);

  // One step on `tape` from `state` (replaced by the next state): the output for x (batch x
  // input). With `grads`, backward adds the parameter gradients into them.
  Var<T> step(Tape<T>& tape, Var<T> x, LstmVars<T>& state, Gradients* grads = nullptr) const;
  // `steps` steps of a batch at once: `inputs` holds them stacked time-major (row t * batch + b
  // is row b's input at step t). The embedding and the output run once over all the rows, the
  // LSTM step by step from `state` (replaced by the last). Returns the outputs stacked alike.
  Var<T> run(Tape<T>& tape, Var<T> inputs, int steps, LstmVars<T>& state,
             Gradients* grads = nullptr) const;
  // One step without a tape (an actor's), updating `state` in place.
  MatrixT<T> predict_step(const MatrixT<T>& x, LstmState<T>& state) const;

  template <typename U>
  BasicRecurrentNetwork<U> cast() const {
    return BasicRecurrentNetwork<U>(embedding_.template cast<U>(), lstm_.template cast<U>(),
                                    output_.template cast<U>());
  }

 private:
  BasicNetwork<T> embedding_;
  BasicLstm<T> lstm_;
  BasicNetwork<T> output_;
};

using RecurrentNetwork = BasicRecurrentNetwork<float>;

// {"type": "recurrent", "embedding": <network file>, "lstm": <lstm_to_json>, "output": <network
// file>} (docs/formats.md, "Network files"); the reader checks that the parts chain and throws
// InputError naming the part that is wrong.
nlohmann::json recurrent_network_to_json(const RecurrentNetwork& network);
RecurrentNetwork recurrent_network_from_json(const nlohmann::json& json);

}  // namespace sa_rl::nn
