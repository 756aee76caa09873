#include "sa_rl/algorithms/trainer_state.h"

#include <filesystem>
#include <functional>

#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

std::string in(const TrainerState& s, const std::string& name) {
  return (s.where.empty() ? std::string("checkpoint") : s.where) + "/" + name;
}

template <typename Map>
const typename Map::mapped_type& entry(const Map& map, const std::string& key,
                                       const std::string& where) {
  const auto it = map.find(key);
  if (it == map.end()) throw InputError(where + ": missing");
  return it->second;
}

// Into `dir` (an existing, empty staging directory or subdirectory of one).
void write_into(const std::string& dir, const TrainerState& s) {
  for (const auto& [stem, network] : s.networks)
    nn::save_network_file(dir + "/" + stem + ".json", network);
  if (!s.optimizers.empty()) {
    nlohmann::json optimizer = nlohmann::json::object();
    for (const auto& [name, adam] : s.optimizers) optimizer[name] = adam_state_json(adam);
    write_file_atomically(dir + "/optimizer.json", optimizer.dump() + "\n");
  }
  for (const auto& [name, bytes] : s.files) write_file_atomically(dir + "/" + name, bytes);
  for (const auto& [name, part] : s.parts) {
    std::filesystem::create_directories(dir + "/" + name);
    write_into(dir + "/" + name, part);
  }
  // Last: a directory with a state.json is complete.
  write_file_atomically(dir + "/state.json", s.state.dump(1) + "\n");
}

nlohmann::json parse(const std::string& text, const std::string& where) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw InputError(where + ": not valid JSON");
  }
}

// `prefix` is the part's path inside the pinned directory ("" or "adversary/").
TrainerState read_from(const PinnedDirectory& pinned, const std::string& dir,
                       const std::string& prefix, const TrainerState& layout) {
  TrainerState s;
  s.where = dir + (prefix.empty() ? "" : "/" + prefix.substr(0, prefix.size() - 1));
  auto read = [&](const std::string& name) {
    const std::string where = s.where + "/" + name;
    if (!pinned.exists(prefix + name)) throw InputError(where + ": missing");
    try {
      return read_file(pinned.path(prefix + name));
    } catch (const InputError&) {
      throw InputError(where + ": cannot open file");
    }
  };
  s.state = parse(read("state.json"), s.where + "/state.json");
  if (!s.state.is_object()) throw InputError(s.where + "/state.json: expected an object");
  for (const auto& [stem, unused] : layout.networks) {
    const std::string name = stem + ".json";
    s.networks[stem] = nn::parse_network_file(read(name), s.where + "/" + name);
  }
  if (!layout.optimizers.empty()) {
    const std::string where = s.where + "/optimizer.json";
    const nlohmann::json optimizer = parse(read("optimizer.json"), where);
    if (!optimizer.is_object()) throw InputError(where + ": expected an object");
    for (const auto& [name, unused] : layout.optimizers) {
      if (!optimizer.contains(name)) throw InputError(where + ": no entry '" + name + "'");
      s.optimizers[name] = adam_state_from_json(optimizer[name], where + ": " + name);
    }
  }
  for (const auto& [name, unused] : layout.files) {
    if (pinned.exists(prefix + name)) s.files[name] = read(name);
  }
  for (const auto& [name, part] : layout.parts) {
    if (!pinned.exists(prefix + name + "/state.json"))
      throw InputError(s.where + "/" + name + ": missing (a checkpoint of another algorithm?)");
    s.parts[name] = read_from(pinned, dir, prefix + name + "/", part);
  }
  return s;
}

}  // namespace

const nn::NetworkFile& TrainerState::network(const std::string& stem) const {
  return entry(networks, stem, in(*this, stem + ".json"));
}
const nn::AdamState& TrainerState::optimizer(const std::string& name) const {
  return entry(optimizers, name, in(*this, "optimizer.json") + ": " + name);
}
const std::string& TrainerState::file(const std::string& name) const {
  return entry(files, name, in(*this, name));
}
const TrainerState& TrainerState::part(const std::string& name) const {
  return entry(parts, name, in(*this, name));
}

uint64_t TrainerState::unsigned_field(const std::string& key) const {
  if (!state.contains(key) || !state[key].is_number_unsigned())
    throw InputError(in(*this, "state.json") + ": expected an unsigned integer '" + key + "'");
  return state[key].get<uint64_t>();
}
int64_t TrainerState::integer_field(const std::string& key) const {
  if (!state.contains(key) || !state[key].is_number_integer())
    throw InputError(in(*this, "state.json") + ": expected an integer '" + key + "'");
  return state[key].get<int64_t>();
}
std::string TrainerState::string_field(const std::string& key) const {
  if (!state.contains(key) || !state[key].is_string())
    throw InputError(in(*this, "state.json") + ": expected a string '" + key + "'");
  return state[key].get<std::string>();
}

void write_trainer_state(const std::string& dir, const TrainerState& s) {
  replace_directory_atomically(dir, [&](const std::string& staging) { write_into(staging, s); });
}

TrainerState read_trainer_state(const std::string& dir, const TrainerState& layout) {
  // A writer may swap the directory while we read: read again from the new one.
  for (int attempt = 0;; ++attempt) {
    if (!std::filesystem::is_directory(dir))
      throw InputError(dir + ": not a directory (a learner checkpoint is a directory)");
    const PinnedDirectory pinned(dir);
    try {
      return read_from(pinned, dir, "", layout);
    } catch (const InputError&) {
      if (!pinned.replaced() || attempt >= 4) throw;
    }
  }
}

nlohmann::json adam_state_json(const nn::AdamState& a) {
  return {{"steps", a.steps}, {"m", a.m}, {"v", a.v}};
}

nn::AdamState adam_state_from_json(const nlohmann::json& j, const std::string& where) {
  try {
    nn::AdamState a{j.at("steps").get<long>(), j.at("m").get<std::vector<float>>(),
                    j.at("v").get<std::vector<float>>()};
    if (a.steps < 0) throw InputError(where + ": negative step count");
    if (a.v.size() != a.m.size()) throw InputError(where + ": m and v of different sizes");
    return a;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where + ": " + e.what());
  }
}

void check_fits(const nn::Adam& adam, const nn::AdamState& s, const std::string& where) {
  if (!adam.fits(s)) throw InputError(where + ": optimizer moments of the wrong size");
}

void check_optimizers(const TrainerState& s, const NamedOptimizers& optimizers) {
  for (const auto& [name, adam] : optimizers)
    check_fits(*adam, s.optimizer(name), s.where + "/optimizer.json: " + name);
}

void restore_optimizers(const TrainerState& s, const NamedOptimizers& optimizers) {
  check_optimizers(s, optimizers);
  for (const auto& [name, adam] : optimizers) adam->restore(s.optimizer(name));
}

void restore_rng(const TrainerState& s, const std::string& key, Rng& rng) {
  try {
    Rng restored = rng;
    restored.restore(s.state.at(key).get<std::vector<uint64_t>>());
    rng = restored;
  } catch (const std::exception& e) {
    throw InputError(s.where + "/state.json: " + key + ": " + e.what());
  }
}

}  // namespace sa_rl::algorithms
