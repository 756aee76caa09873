#include "sa_rl/nn/network_json.h"

#include <cmath>
#include <limits>

#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"

namespace sa_rl::nn {

using nlohmann::json;

namespace {

constexpr const char* kFormat = "sa_rl.network";
constexpr int kVersion = 1;
// Caps on what a file or message may ask us to allocate (checked before allocating).
constexpr long long kMaxDimension = 1 << 16;       // any one size: units, channels, kernel
constexpr long long kMaxActivations = 1 << 20;     // a layer's output (or the input), flattened
constexpr long long kMaxParameters = 1LL << 26;    // the whole network (256 MB of floats)
constexpr size_t kMaxFileBytes = size_t{1} << 31;  // a network file's text

// a * b, or -1 if it exceeds `cap` (or overflows).
long long capped_product(long long a, long long b, long long cap) {
  if (a < 0 || b < 0) return -1;
  if (a != 0 && b > cap / a) return -1;
  return a * b;
}

json floats(const float* data, size_t n) {
  json a = json::array();
  for (size_t i = 0; i < n; ++i) a.push_back(static_cast<double>(data[i]));
  return a;
}

// Reads a key of `obj` with an error naming its path.
class Reader {
 public:
  Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {}

  const json& at(const std::string& key) const {
    if (!j_.is_object()) fail(path_, "expected an object");
    auto it = j_.find(key);
    if (it == j_.end()) fail(sub(key), "missing key");
    return *it;
  }
  bool has(const std::string& key) const { return j_.is_object() && j_.contains(key); }
  Reader child(const std::string& key) const { return Reader(at(key), sub(key)); }

  int integer(const std::string& key, int min_value, long long max_value = kMaxDimension) const {
    const json& v = at(key);
    if (!v.is_number_integer() ||
        (v.is_number_unsigned() &&
         v.get<unsigned long long>() > static_cast<unsigned long long>(max_value)) ||
        v.get<long long>() < min_value || v.get<long long>() > max_value) {
      fail(sub(key), "expected an integer in [" + std::to_string(min_value) + ", " +
                         std::to_string(max_value) + "]");
    }
    return static_cast<int>(v.get<long long>());
  }
  double number(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_number()) fail(sub(key), "expected a number");
    return v.get<double>();
  }
  std::string string(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_string()) fail(sub(key), "expected a string");
    return v.get<std::string>();
  }
  template <typename T>
  std::vector<T> numbers(const std::string& key, size_t expected_size) const {
    const json& v = at(key);
    if (!v.is_array()) fail(sub(key), "expected an array of numbers");
    if (expected_size != SIZE_MAX && v.size() != expected_size) {
      fail(sub(key), "expected " + std::to_string(expected_size) + " numbers, got " +
                         std::to_string(v.size()));
    }
    std::vector<T> out;
    out.reserve(v.size());
    for (size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_number()) fail(sub(key) + "[" + std::to_string(i) + "]", "expected a number");
      const double x = v[i].get<double>();
      if (!std::isfinite(x)) fail(sub(key) + "[" + std::to_string(i) + "]", "not finite");
      if (x < static_cast<double>(std::numeric_limits<T>::lowest()) ||
          x > static_cast<double>(std::numeric_limits<T>::max()))
        fail(sub(key) + "[" + std::to_string(i) + "]", "out of range");
      out.push_back(static_cast<T>(x));
    }
    return out;
  }
  std::string sub(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  [[noreturn]] static void fail(const std::string& path, const std::string& what) {
    throw InputError(path + ": " + what);
  }

 private:
  const json& j_;
  std::string path_;
};

void check_weight_shape(const Reader& layer, const std::vector<int>& expected) {
  const Reader w = layer.child("weight");
  const std::vector<int> shape = w.numbers<int>("shape", SIZE_MAX);
  if (shape != expected) {
    std::string want;
    for (int d : expected) want += (want.empty() ? "" : ", ") + std::to_string(d);
    Reader::fail(w.sub("shape"), "expected [" + want + "]");
  }
}

Network read_layers(const Reader& root);
// log_std, the scales and the filter, sized by the network read before.
void read_heads(const Reader& root, NetworkFile& file);

// "input" and "layers" of a feed-forward network into j.
void write_layers(const Network& net, json& j) {
  const bool image = !net.layers().empty() && net.layers()[0].type == LayerType::kConv2d;
  if (image) {
    const Conv2dShape& c = net.layers()[0].conv;
    j["input"] = {{"channels", c.in_channels}, {"height", c.in_height}, {"width", c.in_width}};
  } else {
    j["input"] = {{"size", net.input_size()}};
  }
  json layers = json::array();
  size_t tensor = 0;
  const std::vector<float>& p = net.parameters();
  for (const LayerSpec& l : net.layers()) {
    json lj;
    lj["type"] = to_string(l.type);
    if (l.type != LayerType::kFlatten) {
      const ParameterTensor& w = net.layout().tensors[tensor];
      const ParameterTensor& b = net.layout().tensors[tensor + 1];
      tensor += 2;
      if (l.type == LayerType::kDense) {
        lj["in"] = l.in;
        lj["out"] = l.out;
      } else {
        lj["in_channels"] = l.conv.in_channels;
        lj["in_height"] = l.conv.in_height;
        lj["in_width"] = l.conv.in_width;
        lj["out_channels"] = l.conv.out_channels;
        lj["kernel"] = l.conv.kernel_height;
        lj["stride"] = l.conv.stride;
        lj["padding"] = l.conv.padding;
      }
      lj["activation"] = to_string(l.activation);
      lj["weight"] = {{"shape", w.shape}, {"data", floats(p.data() + w.offset, w.size)}};
      lj["bias"] = floats(p.data() + b.offset, b.size);
    }
    layers.push_back(lj);
  }
  j["layers"] = layers;
}

}  // namespace

json network_to_json(const NetworkFile& file) {
  json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  if (file.recurrent)
    j["recurrent"] = recurrent_network_to_json(*file.recurrent);
  else
    write_layers(file.network, j);
  if (!file.log_std.empty()) j["log_std"] = floats(file.log_std.data(), file.log_std.size());
  if (!file.eps_scale.empty())
    j["eps_scale"] = floats(file.eps_scale.data(), file.eps_scale.size());
  if (!file.action_scale.empty())
    j["action_scale"] = floats(file.action_scale.data(), file.action_scale.size());
  if (file.observation_filter) {
    const ObservationFilter& f = *file.observation_filter;
    std::vector<double> stds(f.size());
    for (int i = 0; i < f.size(); ++i) stds[i] = f.stats().std(i);
    j["observation_filter"] = {{"count", f.stats().count()}, {"mean", f.stats().mean()},
                               {"m2", f.stats().m2()},       {"std", stds},
                               {"clip", f.clip()},           {"frozen", f.frozen()}};
  }
  return j;
}

NetworkFile network_from_json(const json& j) {
  const Reader root(j, "");
  if (root.string("format") != kFormat)
    Reader::fail("format", std::string("expected \"") + kFormat + "\"");
  if (root.integer("version", 0) != kVersion) {
    Reader::fail("version", "expected " + std::to_string(kVersion));
  }
  NetworkFile file;
  if (root.has("recurrent")) {
    try {
      file.recurrent = recurrent_network_from_json(root.at("recurrent"));
    } catch (const InputError& e) {
      Reader::fail("recurrent", e.what());
    }
  } else {
    file.network = read_layers(root);
  }
  read_heads(root, file);
  return file;
}

namespace {

Network read_layers(const Reader& root) {
  const Reader input = root.child("input");
  if (input.has("size")) {
    input.integer("size", 1, kMaxActivations);
  } else if (capped_product(capped_product(input.integer("channels", 1), input.integer("height", 1),
                                           kMaxActivations),
                            input.integer("width", 1), kMaxActivations) < 0) {
    Reader::fail("input", "more than " + std::to_string(kMaxActivations) + " values");
  }
  Network net = input.has("size") ? Network(input.integer("size", 1, kMaxActivations))
                                  : Network(input.integer("channels", 1),
                                            input.integer("height", 1), input.integer("width", 1));
  // Before a layer allocates: its weights fit the cap on the whole network.
  auto check_budget = [&](const Reader& l, long long weights, long long outputs) {
    const long long total = static_cast<long long>(net.parameters().size());
    if (weights < 0 || weights > kMaxParameters - total)
      Reader::fail(l.sub("type"),
                   "the network would exceed " + std::to_string(kMaxParameters) + " parameters");
    if (outputs < 0) Reader::fail(l.sub("type"), "the layer's output is too large");
  };
  const json& layers = root.at("layers");
  if (!layers.is_array() || layers.empty()) Reader::fail("layers", "expected a non-empty array");
  for (size_t i = 0; i < layers.size(); ++i) {
    const Reader l(layers[i], "layers[" + std::to_string(i) + "]");
    const std::string type = l.string("type");
    try {
      if (type == "flatten") {
        net.flatten();
        continue;
      }
      Activation act;
      try {
        act = activation_from_string(l.string("activation"));
      } catch (const InputError& e) {
        Reader::fail(l.sub("activation"), e.what());
      }
      if (type == "dense") {
        const int in = l.integer("in", 1);
        if (in != net.output_size()) {
          Reader::fail(l.sub("in"), "expected " + std::to_string(net.output_size()) +
                                        " (the previous layer's output)");
        }
        const int out = l.integer("out", 1);
        check_budget(l, capped_product(static_cast<long long>(in) + 1, out, kMaxParameters), out);
        net.dense(out, act);
        check_weight_shape(l, {net.layers().back().out, in});
      } else if (type == "conv2d") {
        const int kernel = l.integer("kernel", 1);
        const int out_channels = l.integer("out_channels", 1);
        const long long in_channels = l.integer("in_channels", 1);
        const long long in_height = l.integer("in_height", 1), in_width = l.integer("in_width", 1);
        const long long per_filter = capped_product(
            capped_product(in_channels, kernel, kMaxParameters), kernel, kMaxParameters);
        const long long outputs =
            capped_product(capped_product(out_channels, in_height + 2LL * l.integer("padding", 0),
                                          kMaxActivations),
                           in_width + 2LL * l.integer("padding", 0), kMaxActivations);
        check_budget(
            l, per_filter < 0 ? -1 : capped_product(per_filter + 1, out_channels, kMaxParameters),
            outputs);
        net.conv2d(out_channels, kernel, l.integer("stride", 1), l.integer("padding", 0), act);
        const Conv2dShape& c = net.layers().back().conv;
        if (l.integer("in_channels", 1) != c.in_channels ||
            l.integer("in_height", 1) != c.in_height || l.integer("in_width", 1) != c.in_width) {
          Reader::fail(l.sub("in_channels"), "input shape does not match the previous layer");
        }
        check_weight_shape(l, {c.out_channels, c.in_channels, kernel, kernel});
      } else {
        Reader::fail(l.sub("type"),
                     "unknown layer type '" + type + "' (expected dense, conv2d or flatten)");
      }
    } catch (const std::invalid_argument& e) {
      Reader::fail(l.sub("type"), e.what());
    }
    const ParameterTensor& w = net.layout().tensors[net.layout().tensors.size() - 2];
    const ParameterTensor& b = net.layout().tensors.back();
    const std::vector<float> wd = l.child("weight").numbers<float>("data", w.size);
    const std::vector<float> bd = l.numbers<float>("bias", b.size);
    std::copy(wd.begin(), wd.end(), net.parameters().begin() + static_cast<long>(w.offset));
    std::copy(bd.begin(), bd.end(), net.parameters().begin() + static_cast<long>(b.offset));
  }
  return net;
}

void read_heads(const Reader& root, NetworkFile& file) {
  if (root.has("log_std")) file.log_std = root.numbers<float>("log_std", SIZE_MAX);
  auto scale = [&](const char* key, size_t n, bool zero_ok) {
    std::vector<float> v = root.numbers<float>(key, n);
    for (float x : v) {
      if (!(zero_ok ? x >= 0 : x > 0))
        Reader::fail(key, zero_ok ? "expected values >= 0" : "expected values > 0");
    }
    return v;
  };
  if (root.has("eps_scale"))
    file.eps_scale = scale("eps_scale", static_cast<size_t>(file.input_size()), true);
  if (root.has("action_scale"))
    file.action_scale = scale("action_scale", static_cast<size_t>(file.output_size()), false);
  if (root.has("observation_filter")) {
    const Reader f = root.child("observation_filter");
    const int n = file.input_size();
    const double clip = f.has("clip") ? f.number("clip") : 10.0;
    if (!(clip > 0)) Reader::fail(f.sub("clip"), "expected a positive number");
    ObservationFilter filter(n, clip);
    const json& count_json = f.at("count");
    if (!count_json.is_number_unsigned() &&
        !(count_json.is_number_integer() && count_json.get<long long>() >= 0)) {
      Reader::fail(f.sub("count"), "expected a non-negative integer");
    }
    const uint64_t count = count_json.get<uint64_t>();
    std::vector<double> mean = f.numbers<double>("mean", n);
    std::vector<double> m2;
    if (f.has("m2")) {
      m2 = f.numbers<double>("m2", n);
    } else {
      // Files from elsewhere usually carry std; M2 follows from the sample variance.
      const std::vector<double> stds = f.numbers<double>("std", n);
      for (double s : stds) m2.push_back(s * s * static_cast<double>(count > 1 ? count - 1 : 1));
    }
    try {
      filter.stats().restore(count, std::move(mean), std::move(m2));
    } catch (const std::invalid_argument& e) {
      Reader::fail(f.sub("m2"), e.what());
    }
    if (f.has("frozen")) {
      if (!f.at("frozen").is_boolean()) Reader::fail(f.sub("frozen"), "expected true or false");
      filter.set_frozen(f.at("frozen").get<bool>());
    }
    file.observation_filter = std::move(filter);
  }
}

}  // namespace

json architecture_to_json(const Network& network) {
  NetworkFile file;
  file.network = network;
  json j = network_to_json(file);
  for (json& layer : j["layers"]) {
    if (layer.contains("weight")) layer["weight"].erase("data");
    layer.erase("bias");
  }
  return j;
}

namespace {

// The network of `architecture` with its parameters from parameters[offset...] (offset moved
// past them).
Network network_at(const json& architecture, const std::vector<float>& parameters,
                   size_t& offset) {
  if (!architecture.is_object() || !architecture.contains("layers") ||
      !architecture["layers"].is_array()) {
    throw InputError("architecture: expected an object with a \"layers\" array");
  }
  json j = architecture;
  auto take = [&](size_t n, const std::string& where) {
    if (n > parameters.size() - offset) {
      throw InputError("parameters: " + std::to_string(parameters.size()) +
                       " values, the architecture needs more (at " + where + ")");
    }
    json a = floats(parameters.data() + offset, n);
    offset += n;
    return a;
  };
  for (size_t i = 0; i < j["layers"].size(); ++i) {
    json& layer = j["layers"][i];
    if (!layer.is_object() || !layer.contains("weight"))
      continue;  // flatten (or malformed: reported below)
    const Reader w(layer["weight"], "layers[" + std::to_string(i) + "].weight");
    const std::vector<double> dims = w.numbers<double>("shape", SIZE_MAX);
    if (dims.size() > 4)
      Reader::fail("layers[" + std::to_string(i) + "].weight.shape", "expected at most 4 sizes");
    std::vector<int> shape;
    long long n = 1;
    for (double d : dims) {
      if (!(d >= 1 && d <= static_cast<double>(kMaxDimension)) || d != std::floor(d))
        Reader::fail("layers[" + std::to_string(i) + "].weight.shape",
                     "expected integer sizes in [1, " + std::to_string(kMaxDimension) + "]");
      shape.push_back(static_cast<int>(d));
      n = capped_product(n, static_cast<long long>(d), kMaxParameters);
      if (n < 0)
        Reader::fail("layers[" + std::to_string(i) + "].weight.shape",
                     "more than " + std::to_string(kMaxParameters) + " weights");
    }
    layer["weight"]["data"] =
        take(static_cast<size_t>(n), "layers[" + std::to_string(i) + "].weight");
    layer["bias"] = take(static_cast<size_t>(shape.empty() ? 0 : shape[0]),
                         "layers[" + std::to_string(i) + "].bias");
  }
  return network_from_json(j).network;
}

void check_all_taken(const std::vector<float>& parameters, size_t offset) {
  if (offset != parameters.size()) {
    throw InputError("parameters: " + std::to_string(parameters.size()) +
                     " values, the architecture has " + std::to_string(offset));
  }
}

}  // namespace

Network network_from_architecture(const json& architecture, const std::vector<float>& parameters) {
  size_t offset = 0;
  Network net = network_at(architecture, parameters, offset);
  check_all_taken(parameters, offset);
  return net;
}

json recurrent_architecture_to_json(const RecurrentNetwork& network) {
  return {{"type", "recurrent"},
          {"embedding", architecture_to_json(network.embedding())},
          {"lstm",
           {{"type", "lstm"},
            {"input", network.lstm().input_size()},
            {"hidden", network.lstm().hidden_size()}}},
          {"output", architecture_to_json(network.output())}};
}

bool is_recurrent_architecture(const json& architecture) {
  return architecture.is_object() && architecture.contains("type") &&
         architecture["type"] == "recurrent";
}

std::vector<float> recurrent_parameters(const RecurrentNetwork& network) {
  std::vector<float> p = network.embedding().parameters();
  p.insert(p.end(), network.lstm().parameters().begin(), network.lstm().parameters().end());
  p.insert(p.end(), network.output().parameters().begin(), network.output().parameters().end());
  return p;
}

RecurrentNetwork recurrent_network_from_architecture(const json& architecture,
                                                     const std::vector<float>& parameters) {
  if (!is_recurrent_architecture(architecture) || !architecture.contains("embedding") ||
      !architecture.contains("lstm") || !architecture.contains("output"))
    throw InputError(
        "architecture: expected {\"type\": \"recurrent\", \"embedding\", \"lstm\", \"output\"}");
  const Reader l(architecture["lstm"], "lstm");
  Lstm lstm;
  try {
    lstm = Lstm(l.integer("input", 1, kMaxActivations), l.integer("hidden", 1, kMaxActivations));
  } catch (const std::invalid_argument& e) {
    Reader::fail("lstm", e.what());
  }
  // Each part's share of the parameters in turn.
  size_t offset = 0;
  Network embedding;
  try {
    embedding = network_at(architecture["embedding"], parameters, offset);
  } catch (const InputError& e) {
    throw InputError(std::string("embedding: ") + e.what());
  }
  const size_t n = lstm.parameters().size();
  if (n > parameters.size() - offset)
    throw InputError("parameters: " + std::to_string(parameters.size()) +
                     " values, the architecture needs more (at lstm)");
  std::vector<float> lstm_parameters(parameters.begin() + static_cast<long>(offset),
                                     parameters.begin() + static_cast<long>(offset + n));
  for (float x : lstm_parameters)
    if (!std::isfinite(x)) throw InputError("parameters: a non-finite value in the LSTM's");
  lstm.set_parameters(lstm_parameters);
  offset += n;
  Network output;
  try {
    output = network_at(architecture["output"], parameters, offset);
  } catch (const InputError& e) {
    throw InputError(std::string("output: ") + e.what());
  }
  check_all_taken(parameters, offset);
  try {
    return RecurrentNetwork(std::move(embedding), std::move(lstm), std::move(output));
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("architecture: ") + e.what());
  }
}

const Network& feed_forward_network(const NetworkFile& file, const std::string& where) {
  if (file.recurrent)
    throw InputError(where + ": a recurrent network, where a feed-forward one is expected");
  return file.network;
}

void save_network_file(const std::string& path, const NetworkFile& file) {
  write_file_atomically(path, network_to_json(file).dump(1) + "\n");
}

NetworkFile parse_network_file(const std::string& text, const std::string& name) {
  if (text.size() > kMaxFileBytes)
    throw InputError(name + ": larger than " + std::to_string(kMaxFileBytes) + " bytes");
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(name + ": not valid JSON (" + e.what() + ")");
  }
  try {
    return network_from_json(j);
  } catch (const InputError& e) {
    throw InputError(name + ": " + e.what());
  } catch (const json::exception& e) {
    throw InputError(name + ": " + e.what());
  }
}

NetworkFile load_network_file(const std::string& path) {
  return parse_network_file(read_file(path), path);
}

}  // namespace sa_rl::nn
