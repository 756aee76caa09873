#pragma once

// The project's one YAML config reader. Every accessor knows the file and the key path it was
// reached by, so a bad value produces one line such as
//   config/samdp/toy3.yaml: transitions[4].p: expected a number in [0, 1], got "x"
// thrown as InputError.

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

namespace sa_rl {

class ConfigNode {
 public:
  // Throws InputError if the file cannot be read or parsed.
  static ConfigNode load_file(const std::string& path);
  static ConfigNode from_string(const std::string& yaml, const std::string& source);

  bool has(const std::string& key) const;
  // Required child of a map.
  ConfigNode operator[](const std::string& key) const;
  // Element of a sequence.
  ConfigNode operator[](size_t index) const;
  size_t size() const;
  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  // Map keys in file order.
  std::vector<std::string> keys() const;

  double as_double() const;
  int as_int() const;
  bool as_bool() const;
  std::string as_string() const;
  // The node must be a sequence (of any length, including empty).
  ConfigNode as_sequence() const;
  ConfigNode as_map() const;

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  // Throws InputError "file: path: what".
  [[noreturn]] void fail(const std::string& what) const;
  // Text of the node for messages.
  std::string repr() const;

 private:
  ConfigNode(YAML::Node node, std::string file, std::string path);

  YAML::Node node_;
  std::string file_;
  std::string path_;
};

// The largest step count a config may ask for (env steps, updates): every reader's cap.
constexpr int64_t kMaxConfigSteps = int64_t(1) << 40;

// Value checks shared by the config readers; each fails naming the key and the allowed range.
// An integer in [lo, hi] (capped, so that a config cannot ask for more memory than there is).
int int_in_range(const ConfigNode& node, int lo, int hi);
int64_t int64_in_range(const ConfigNode& node, int64_t lo, int64_t hi);
// A number in [lo, hi], or (lo, hi] when open_lo.
double number_in_range(const ConfigNode& node, double lo, double hi, bool open_lo = false);
// The value among `choices` that the node names; otherwise fails with "expected a, b or c".
template <typename E>
E one_of(const ConfigNode& v, std::initializer_list<std::pair<const char*, E>> choices) {
  const std::string name = v.as_string();
  std::string names;
  size_t i = 0;
  for (const auto& [n, e] : choices) {
    if (name == n) return e;
    if (i > 0) names += i + 1 == choices.size() ? " or " : ", ";
    names += n;
    ++i;
  }
  v.fail("expected " + names + ", got " + v.repr());
}
// Fails for a key not in `allowed`, listing them.
[[noreturn]] void fail_unknown_key(const ConfigNode& value,
                                   const std::vector<std::string>& allowed);

// A config's keys, each with the reader that checks its value and stores it: the one list a
// config's reader and its allowed keys come from (an unknown key fails listing them in order).
template <typename Config>
struct KeyTable {
  using Reader = std::function<void(const ConfigNode&, Config&)>;
  std::vector<std::pair<std::string, Reader>> keys;

  // The entries of a base struct's table, reading into the base part of Config.
  template <typename Base>
  KeyTable& with(const KeyTable<Base>& base) {
    for (const auto& [name, read] : base.keys)
      keys.emplace_back(name, [read](const ConfigNode& v, Config& c) { read(v, c); });
    return *this;
  }
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& entry : keys) out.push_back(entry.first);
    return out;
  }
  // Every key of the map `node` into `c`.
  void read(const ConfigNode& node, Config& c) const {
    for (const std::string& key : node.as_map().keys()) {
      const ConfigNode v = node[key];
      bool known = false;
      for (const auto& [name, reader] : keys) {
        if (name != key) continue;
        reader(v, c);
        known = true;
        break;
      }
      if (!known) fail_unknown_key(v, names());
    }
  }
};

}  // namespace sa_rl
