#pragma once

// The project's one YAML config reader. Every accessor knows the file and the key path it was
// reached by, so a bad value produces one line such as
//   config/samdp/toy3.yaml: transitions[4].p: expected a number in [0, 1], got "x"
// thrown as InputError.

#include <yaml-cpp/yaml.h>

#include <string>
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

}  // namespace sa_rl
