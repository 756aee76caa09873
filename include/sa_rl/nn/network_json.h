#pragma once

// The JSON interchange format for networks (documented in docs/formats.md, "Network files"):
//
// {
//   "format": "sa_rl.network", "version": 1,
//   "input": {"size": 11}                      or {"channels": C, "height": H, "width": W},
//   "layers": [
//     {"type": "dense", "in": 11, "out": 64, "activation": "tanh",
//      "weight": {"shape": [64, 11], "data": [...row-major...]}, "bias": [...64...]},
//     {"type": "conv2d", "in_channels": C, "in_height": H, "in_width": W, "out_channels": O,
//      "kernel": K, "stride": S, "padding": P, "activation": "relu",
//      "weight": {"shape": [O, C, K, K], "data": [...]}, "bias": [...O...]},
//     {"type": "flatten"}
//   ],
//   "log_std": [...],                           optional: Gaussian policy head
//   "observation_filter": {"count": n, "mean": [...], "m2": [...], "std": [...],
//                          "clip": 10.0, "frozen": true}   optional; "m2" or "std" suffices
//   "eps_scale": [...input size...]              optional: the perturbation ball's per-dimension
//                                                scale (DDPG: the state std); absent: 1
//   "action_scale": [...output size...]          optional: per-dimension action std (MAD)
// }
//
// A recurrent network (a recurrent policy's mean) has "recurrent": <recurrent_network_to_json>
// in place of "input" and "layers"; log_std, the filter and the scales are as above.
//
// Floats are written with enough digits to round-trip exactly.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sa_rl/nn/network.h"
#include "sa_rl/nn/observation_filter.h"
#include "sa_rl/nn/recurrent_network.h"

namespace sa_rl::nn {

struct NetworkFile {
  Network network;  // empty when `recurrent` is set
  // A recurrent policy's mean (nn/recurrent_network.h) in place of `network`.
  std::optional<RecurrentNetwork> recurrent;
  std::vector<float> log_std;  // empty when the network has no Gaussian head
  std::optional<ObservationFilter> observation_filter;
  // The attack/certificate ball |s'_i - s_i| <= eps * eps_scale_i (empty: 1), and the action
  // std MAD divides by (empty: 1).
  std::vector<float> eps_scale, action_scale;

  int input_size() const { return recurrent ? recurrent->input_size() : network.input_size(); }
  int output_size() const { return recurrent ? recurrent->output_size() : network.output_size(); }
};

nlohmann::json network_to_json(const NetworkFile& file);
// Throws InputError naming the offending key (e.g. "layers[1].weight.shape").
NetworkFile network_from_json(const nlohmann::json& json);

// The architecture alone (the format above without "data", "bias", "log_std" and the filter)
// and its inverse with the flat parameter vector in layout order: how messages carry networks.
nlohmann::json architecture_to_json(const Network& network);
// Throws InputError if the architecture is malformed or `parameters` has the wrong size or a
// non-finite entry.
Network network_from_architecture(const nlohmann::json& architecture,
                                  const std::vector<float>& parameters);

// The same for recurrent networks: {"type": "recurrent", "embedding": <architecture>, "lstm":
// {"type": "lstm", "input": N, "hidden": H}, "output": <architecture>}, the parameters the
// embedding's, the LSTM's and the output's in turn (recurrent_parameters).
nlohmann::json recurrent_architecture_to_json(const RecurrentNetwork& network);
bool is_recurrent_architecture(const nlohmann::json& architecture);
RecurrentNetwork recurrent_network_from_architecture(const nlohmann::json& architecture,
                                                     const std::vector<float>& parameters);
std::vector<float> recurrent_parameters(const RecurrentNetwork& network);

// The file's feed-forward network; InputError naming `where` if it holds a recurrent one (for
// the readers that take feed-forward networks only: critics, learned adversaries, certificates).
const Network& feed_forward_network(const NetworkFile& file, const std::string& where);

// Atomic write (temp file + rename).
void save_network_file(const std::string& path, const NetworkFile& file);
// Errors are prefixed with the path.
NetworkFile load_network_file(const std::string& path);
// The same from the file's text; `name` names it in errors.
NetworkFile parse_network_file(const std::string& text, const std::string& name);

}  // namespace sa_rl::nn
