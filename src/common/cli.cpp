#include "sa_rl/common/cli.h"

#include <cmath>
#include <iostream>
#include <sstream>

#include "sa_rl/common/error.h"

namespace sa_rl {

CommandLine::CommandLine(std::string program, std::string summary, std::vector<OptionSpec> options)
    : program_(std::move(program)), summary_(std::move(summary)), options_(std::move(options)) {}

const OptionSpec& CommandLine::spec(const std::string& name) const {
  for (const OptionSpec& o : options_) {
    if (o.name == name) return o;
  }
  std::string names;
  for (const OptionSpec& o : options_) names += (names.empty() ? "--" : ", --") + o.name;
  throw InputError("unknown option --" + name + " (options: " + names + ", --help)");
}

bool CommandLine::parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    // roslaunch appends remapping arguments (__name:=..., __log:=...) to every node it starts.
    if (arg.rfind("__", 0) == 0 && arg.find(":=") != std::string::npos) continue;
    if (arg == "--help" || arg == "-h") {
      std::cout << usage();
      return false;
    }
    if (arg.rfind("--", 0) != 0) throw InputError("unexpected argument '" + arg + "'; see --help");
    std::string name = arg.substr(2), inline_value;
    const size_t eq = name.find('=');
    const bool has_inline = eq != std::string::npos;
    if (has_inline) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const OptionSpec& o = spec(name);
    if (o.value_name.empty()) {
      if (has_inline) throw InputError("option --" + name + " takes no value");
      values_[name] = "";
    } else if (has_inline) {
      values_[name] = inline_value;
    } else {
      if (i + 1 >= argc) throw InputError("option --" + name + " needs a value " + o.value_name);
      values_[name] = argv[++i];
    }
  }
  return true;
}

bool CommandLine::flag(const std::string& name) const {
  spec(name);
  return values_.count(name) > 0;
}

std::optional<std::string> CommandLine::value(const std::string& name) const {
  spec(name);
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string CommandLine::required(const std::string& name) const {
  auto v = value(name);
  if (!v) throw InputError("missing option --" + name + " " + spec(name).value_name);
  return *v;
}

double CommandLine::number(const std::string& name, double fallback) const {
  auto v = value(name);
  if (!v) return fallback;
  try {
    size_t used = 0;
    const double x = std::stod(*v, &used);
    if (used == v->size() && std::isfinite(x)) return x;
  } catch (const std::exception&) {
  }
  throw InputError("option --" + name + ": expected a number, got '" + *v + "'");
}

std::string CommandLine::usage() const {
  std::ostringstream out;
  out << "usage: " << program_;
  for (const OptionSpec& o : options_) {
    out << " [--" << o.name << (o.value_name.empty() ? "" : " " + o.value_name) << "]";
  }
  out << "\n" << summary_ << "\n\noptions:\n";
  for (const OptionSpec& o : options_) {
    std::string left = "  --" + o.name + (o.value_name.empty() ? "" : " " + o.value_name);
    if (left.size() < 26) left.resize(26, ' ');
    out << left << " " << o.help << "\n";
  }
  return out.str();
}

int run_tool_main(const char* tool, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << tool << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << tool << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace sa_rl
