#include "sa_rl/common/config.h"

#include <cmath>
#include <fstream>

#include "sa_rl/common/error.h"

namespace sa_rl {

ConfigNode::ConfigNode(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

ConfigNode ConfigNode::load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  try {
    return ConfigNode(YAML::Load(in), path, "");
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": not valid YAML (line " + std::to_string(e.mark.line + 1) + ": " +
                     e.msg + ")");
  }
}

ConfigNode ConfigNode::from_string(const std::string& yaml, const std::string& source) {
  try {
    return ConfigNode(YAML::Load(yaml), source, "");
  } catch (const YAML::Exception& e) {
    throw InputError(source + ": not valid YAML (line " + std::to_string(e.mark.line + 1) + ": " +
                     e.msg + ")");
  }
}

void ConfigNode::fail(const std::string& what) const {
  throw InputError(file_ + ": " + (path_.empty() ? std::string("top level") : path_) + ": " + what);
}

std::string ConfigNode::repr() const {
  if (!node_.IsDefined() || node_.IsNull()) return "nothing";
  if (node_.IsScalar()) return "\"" + node_.Scalar() + "\"";
  return node_.IsSequence() ? "a list" : "a map";
}

bool ConfigNode::has(const std::string& key) const {
  return node_.IsMap() && node_[key].IsDefined() && !node_[key].IsNull();
}

ConfigNode ConfigNode::operator[](const std::string& key) const {
  if (!node_.IsMap()) fail("expected a map, got " + repr());
  const std::string sub = path_.empty() ? key : path_ + "." + key;
  if (!has(key)) ConfigNode(YAML::Node(), file_, sub).fail("missing key");
  return ConfigNode(node_[key], file_, sub);
}

ConfigNode ConfigNode::operator[](size_t index) const {
  if (!node_.IsSequence() || index >= node_.size()) fail("no element " + std::to_string(index));
  return ConfigNode(node_[index], file_, path_ + "[" + std::to_string(index) + "]");
}

size_t ConfigNode::size() const { return node_.size(); }

std::vector<std::string> ConfigNode::keys() const {
  if (!node_.IsMap()) fail("expected a map, got " + repr());
  std::vector<std::string> out;
  for (const auto& kv : node_) out.push_back(kv.first.as<std::string>());
  return out;
}

double ConfigNode::as_double() const {
  double v = 0;
  if (!node_.IsScalar() || !YAML::convert<double>::decode(node_, v) || std::isnan(v)) {
    fail("expected a number, got " + repr());
  }
  return v;
}

int ConfigNode::as_int() const {
  int v = 0;
  if (!node_.IsScalar() || !YAML::convert<int>::decode(node_, v)) {
    fail("expected an integer, got " + repr());
  }
  return v;
}

bool ConfigNode::as_bool() const {
  bool v = false;
  if (!node_.IsScalar() || !YAML::convert<bool>::decode(node_, v)) {
    fail("expected true or false, got " + repr());
  }
  return v;
}

std::string ConfigNode::as_string() const {
  if (!node_.IsScalar()) fail("expected a string, got " + repr());
  return node_.Scalar();
}

ConfigNode ConfigNode::as_sequence() const {
  if (!node_.IsSequence()) fail("expected a list, got " + repr());
  return *this;
}

ConfigNode ConfigNode::as_map() const {
  if (!node_.IsMap()) fail("expected a map, got " + repr());
  return *this;
}

int int_in_range(const ConfigNode& node, int lo, int hi) {
  return static_cast<int>(int64_in_range(node, lo, hi));
}

int64_t int64_in_range(const ConfigNode& node, int64_t lo, int64_t hi) {
  const double v = node.as_double();
  if (!(v >= static_cast<double>(lo) && v <= static_cast<double>(hi)) || v != std::floor(v)) {
    node.fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
              "], got " + node.repr());
  }
  return static_cast<int64_t>(v);
}

double number_in_range(const ConfigNode& node, double lo, double hi, bool open_lo) {
  const double v = node.as_double();
  if (!(open_lo ? v > lo : v >= lo) || !(v <= hi)) {
    node.fail("expected a number in " + std::string(open_lo ? "(" : "[") + std::to_string(lo) +
              ", " + std::to_string(hi) + "], got " + node.repr());
  }
  return v;
}

void fail_unknown_key(const ConfigNode& value, const std::vector<std::string>& allowed) {
  std::string names;
  for (const std::string& a : allowed) names += (names.empty() ? "" : ", ") + a;
  value.fail("unknown key (allowed: " + names + ")");
}

}  // namespace sa_rl
