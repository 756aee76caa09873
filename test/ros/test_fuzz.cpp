// Fuzz test: mutated messages, files and configs through the validation the nodes and tools
// use (conversions, request checks, network and checkpoint parsing, the YAML loader). Every
// input must be accepted or refused with an InputError; anything else (a crash, another
// exception, an accepted input the node could not use) fails. SARL_FUZZ_ITERATIONS sets the
// count per input type (default 3 x 10^5, which keeps `./sarl test` within its 15 minutes; 10^6
// take ~2 min on two threads).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <string>
#include <thread>

#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/ros/certifier.h"
#include "sa_rl/ros/conversions.h"

namespace sa_rl::ros_bridge {
namespace {

long iterations() {
  const char* n = std::getenv("SARL_FUZZ_ITERATIONS");
  return n != nullptr ? std::max(1L, std::atol(n)) : 300000L;
}

// Runs `one(rng)` `iterations()` times on two threads; counts what escapes other than
// InputError, with the first such message.
struct Outcome {
  long accepted = 0, refused = 0, escaped = 0;
  std::string first_escape;
};

Outcome fuzz(const std::function<void(Rng&)>& one, uint64_t seed) {
  const long n = iterations();
  Outcome parts[2];
  auto work = [&](int part) {
    Rng rng(seed * 2 + static_cast<uint64_t>(part));
    Outcome& o = parts[part];
    for (long i = part; i < n; i += 2) {
      try {
        one(rng);
        ++o.accepted;
      } catch (const InputError&) {
        ++o.refused;
      } catch (const std::exception& e) {
        if (o.escaped++ == 0) o.first_escape = e.what();
      }
    }
  };
  std::thread other(work, 1);
  work(0);
  other.join();
  Outcome all;
  for (const Outcome& o : parts) {
    all.accepted += o.accepted;
    all.refused += o.refused;
    all.escaped += o.escaped;
    if (all.first_escape.empty()) all.first_escape = o.first_escape;
  }
  return all;
}

void expect_clean(const Outcome& o, const char* what) {
  EXPECT_EQ(o.escaped, 0) << what << ": first escape: " << o.first_escape;
  EXPECT_EQ(o.accepted + o.refused + o.escaped, iterations());
  // Both sides exercised: the mutations neither always break nor never break the input.
  EXPECT_GT(o.refused, 0) << what;
  EXPECT_GT(o.accepted, 0) << what;
  std::printf("%s: %ld accepted, %ld refused\n", what, o.accepted, o.refused);
}

// Values that break naive code: boundaries, non-finite, huge.
float nasty_float(Rng& rng) {
  static const float kValues[] = {0.0f,
                                  -0.0f,
                                  1.0f,
                                  -1.0f,
                                  std::numeric_limits<float>::quiet_NaN(),
                                  std::numeric_limits<float>::infinity(),
                                  -std::numeric_limits<float>::infinity(),
                                  std::numeric_limits<float>::max(),
                                  std::numeric_limits<float>::denorm_min(),
                                  1e30f};
  return rng.uniform() < 0.5 ? kValues[rng.uniform_int(10)]
                             : static_cast<float>(rng.uniform(-100, 100));
}

uint32_t nasty_u32(Rng& rng) {
  static const uint32_t kValues[] = {
      0u,       1u,       2u,          3u,          4u,          64u,           65535u,  65536u,
      1u << 20, 1u << 31, 0xffffffffu, 0xfffffffeu, 0x80000001u, 1u << 16 | 1u, 1u << 26};
  return rng.uniform() < 0.8 ? kValues[rng.uniform_int(15)] : static_cast<uint32_t>(rng.next_u64());
}

template <typename V>
void mutate_array(V& v, Rng& rng) {
  using T = typename V::value_type;
  switch (rng.uniform_int(4)) {
    case 0:  // off by one, either way
      if (!v.empty() && rng.uniform() < 0.5)
        v.pop_back();
      else
        v.push_back(T{});
      break;
    case 1:
      v.resize(rng.uniform_int(3 * v.size() + 2));
      break;
    case 2:
      v.clear();
      break;
    default:
      if (!v.empty()) {
        if constexpr (std::is_floating_point_v<T>)
          v[rng.uniform_int(v.size())] = static_cast<T>(nasty_float(rng));
        else
          v[rng.uniform_int(v.size())] = static_cast<T>(rng.next_u64());
      }
  }
}

// Text mutations: bit flips, structural characters, tokens that overflow or mean nothing.
std::string mutate_text(std::string s, Rng& rng) {
  static const char* kTokens[] = {
      "1e309", "-1",          "4294967296", "null",  "[]",     "{}",    "NaN",
      "-0",    "99999999999", "true",       "\"x\"", "0.5",    "65537", "[[[[",
      "}}}",   ":",           ",",          "\n- ",  "1e-400", "-1e40", "18446744073709551616"};
  const int edits = 1 + static_cast<int>(rng.uniform_int(3));
  for (int e = 0; e < edits && !s.empty(); ++e) {
    const size_t at = rng.uniform_int(s.size());
    switch (rng.uniform_int(5)) {
      case 0:
        s[at] = static_cast<char>(s[at] ^ (1 << rng.uniform_int(8)));
        break;
      case 1:
        s[at] = "[]{}:,\"-9e. \n0"[rng.uniform_int(14)];
        break;
      case 2:
        s.insert(at, kTokens[rng.uniform_int(sizeof(kTokens) / sizeof(*kTokens))]);
        break;
      case 3:
        s.erase(at, 1 + rng.uniform_int(std::min<size_t>(16, s.size() - at)));
        break;
      default: {
        // Replace the number at `at` (if any) with a token.
        size_t end = at;
        while (end < s.size() && (std::isdigit(static_cast<unsigned char>(s[end])) ||
                                  s[end] == '.' || s[end] == '-' || s[end] == 'e'))
          ++end;
        s.replace(at, end - at, kTokens[rng.uniform_int(sizeof(kTokens) / sizeof(*kTokens))]);
      }
    }
  }
  return s;
}

PolicySnapshot small_snapshot() {
  Rng rng(3);
  PolicySnapshot s;
  s.version = 3;
  s.algorithm = "ppo";
  s.policy.network = nn::Network::mlp(3, {4}, 2, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.policy.network.initialize_uniform(rng);
  s.policy.log_std = {-0.5f, -0.4f};
  nn::ObservationFilter f(3, 10.0);
  nn::Matrix obs = nn::Matrix::Random(20, 3);
  f.apply(obs);
  s.policy.observation_filter = f;
  s.value = nn::Network::mlp(3, {4}, 1, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.value->initialize_uniform(rng);
  return s;
}

TEST(Fuzz, Rollouts) {
  algorithms::StepChunk c;
  c.steps = 2;
  c.envs = 2;
  c.raw_observations = nn::Matrix::Random(4, 3);
  c.observations = nn::Matrix::Random(4, 3);
  c.actions = nn::Matrix::Random(4, 2);
  c.log_probs = c.values = c.rewards = c.final_values = nn::Matrix::Random(4, 1);
  c.terminated = {0, 0, 1, 0};
  c.truncated = {0, 0, 0, 1};
  c.perturbed = {1, 1, 1, 1};
  c.last_values = nn::Matrix::Random(2, 1);
  c.finished.push_back({0, 5.0, 2, false});
  const Rollout valid = to_msg(c, {1, 2, 3, 4, 5});
  ASSERT_NO_THROW(chunk_from_msg(valid));
  const Outcome o = fuzz(
      [&](Rng& rng) {
        Rollout m = valid;
        for (int k = 1 + static_cast<int>(rng.uniform_int(3)); k > 0; --k) {
          switch (rng.uniform_int(16)) {
            case 0:
              m.steps = nasty_u32(rng);
              break;
            case 1:
              m.envs = nasty_u32(rng);
              break;
            case 2:
              m.observation_size = nasty_u32(rng);
              break;
            case 3:
              m.action_size = nasty_u32(rng);
              break;
            case 4:
              mutate_array(m.observations, rng);
              break;
            case 5:
              mutate_array(m.policy_observations, rng);
              break;
            case 6:
              mutate_array(m.actions, rng);
              break;
            case 7:
              mutate_array(m.rewards, rng);
              break;
            case 8:
              mutate_array(m.terminated, rng);
              break;
            case 9:
              mutate_array(m.truncated, rng);
              break;
            case 10:
              mutate_array(m.perturbed, rng);
              break;
            case 11:
              mutate_array(m.log_probs, rng);
              break;
            case 12:
              mutate_array(m.final_values, rng);
              break;
            case 13:
              mutate_array(m.last_values, rng);
              break;
            case 14:
              mutate_array(m.episode_returns, rng);
              break;
            default:
              mutate_array(m.episode_lengths, rng);
          }
        }
        const algorithms::StepChunk back = chunk_from_msg(m);
        // Accepted: every matrix as large as the message says (what the learner indexes).
        const long rows = static_cast<long>(back.steps) * back.envs;
        if (back.observations.rows() != rows || back.rewards.rows() != rows ||
            static_cast<long>(back.terminated.size()) != rows ||
            static_cast<long>(back.perturbed.size()) != rows ||
            back.last_values.rows() != back.envs)
          throw std::logic_error("an accepted rollout with inconsistent sizes");
      },
      11);
  expect_clean(o, "Rollout");
}

TEST(Fuzz, PolicyParams) {
  // An ATLA version, so that the adversary's fields are fuzzed too.
  PolicySnapshot atla = small_snapshot();
  {
    Rng rng(4);
    atla.atla_role = "adversary";
    atla.atla_eps = 0.1;
    atla.atla_adversary = nn::NetworkFile{};
    atla.atla_adversary->network =
        nn::Network::mlp(3, {4}, 3, nn::Activation::kTanh, nn::Activation::kIdentity);
    atla.atla_adversary->network.initialize_uniform(rng);
    atla.atla_adversary->log_std = {0.0f, 0.1f, -0.1f};
    atla.atla_adversary->observation_filter = atla.policy.observation_filter;
    atla.atla_adversary_value = *atla.value;
  }
  PolicyParams valid = to_msg(atla);
  set_grants(valid, {{1, {0, 7}, 512}, {2, {1, 8}, 512}});
  ASSERT_NO_THROW(snapshot_from_msg(valid));
  const Outcome o = fuzz(
      [&](Rng& rng) {
        PolicyParams m = valid;
        for (int k = 1 + static_cast<int>(rng.uniform_int(2)); k > 0; --k) {
          switch (rng.uniform_int(15)) {
            case 0:
            case 1:
              m.policy.architecture = mutate_text(m.policy.architecture, rng);
              break;
            case 10:
              m.atla_adversary.architecture = mutate_text(m.atla_adversary.architecture, rng);
              break;
            case 11:
              mutate_array(m.atla_adversary.parameters, rng);
              break;
            case 12:
              mutate_array(m.atla_adversary_log_std, rng);
              break;
            case 13:
              mutate_array(m.atla_adversary_filter.mean, rng);
              m.atla_eps = nasty_float(rng);
              break;
            case 14:
              m.atla_role = mutate_text(m.atla_role, rng);
              m.atla_adversary_value.architecture =
                  mutate_text(m.atla_adversary_value.architecture, rng);
              break;
            case 2:
              m.value.architecture = mutate_text(m.value.architecture, rng);
              break;
            case 3:
              mutate_array(m.policy.parameters, rng);
              break;
            case 4:
              mutate_array(m.value.parameters, rng);
              break;
            case 5:
              mutate_array(m.log_std, rng);
              break;
            case 6:
              mutate_array(m.observation_filter.mean, rng);
              break;
            case 7:
              mutate_array(m.observation_filter.m2, rng);
              m.observation_filter.clip = nasty_float(rng);
              break;
            case 8:
              mutate_array(m.share_steps, rng);
              break;
            default:
              mutate_array(m.share_actor_epochs, rng);
          }
        }
        const PolicySnapshot s = snapshot_from_msg(m);
        grants_from_msg(m);
        // Accepted: the actor can act with it.
        const nn::Matrix x = nn::Matrix::Zero(1, s.policy.network.input_size());
        s.policy.network.predict(x);
        if (!s.atla_role.empty()) {
          s.atla_adversary->network.predict(x);
          s.atla_adversary_value->predict(x);
          if (!(s.atla_eps > 0))
            throw std::logic_error("an accepted ATLA version without a budget");
        }
      },
      12);
  expect_clean(o, "PolicyParams");
}

// The fields a Perturb and a Certify request share: the batch of observations and eps.
template <typename Request>
bool mutate_batch(Request& r, Rng& rng) {
  switch (rng.uniform_int(5)) {
    case 0:
      r.batch = nasty_u32(rng);
      return true;
    case 1:
      r.observation_size = nasty_u32(rng);
      return true;
    case 2:
      mutate_array(r.observations, rng);
      return true;
    case 3:
      r.eps = nasty_float(rng);
      return true;
    default:
      return false;  // the caller mutates one of its own fields
  }
}

TEST(Fuzz, PerturbAndCertifyRequests) {
  Perturb::Request perturb;
  perturb.attack = "random";
  perturb.eps = 0.1;
  perturb.batch = 2;
  perturb.observation_size = 3;
  perturb.observations = {0, 1, 2, 3, 4, 5};
  const Outcome p = fuzz(
      [&](Rng& rng) {
        Perturb::Request r = perturb;
        if (!mutate_batch(r, rng)) r.attack = mutate_text(r.attack, rng);
        if (const auto problem = perturb_request_problem(r, 3)) throw InputError(problem->reason);
      },
      13);
  expect_clean(p, "Perturb request");

  const PolicySnapshot policy = small_snapshot();
  Certify::Request certify;
  certify.kind = "kl";
  certify.method = "crown";
  certify.eps = 0.1;
  certify.batch = 2;
  certify.observation_size = 3;
  certify.observations = {0, 1, 2, 3, 4, 5};
  const Outcome c = fuzz(
      [&](Rng& rng) {
        Certify::Request r = certify;
        if (!mutate_batch(r, rng)) {
          if (rng.uniform() < 0.5)
            r.kind = mutate_text(r.kind, rng);
          else
            r.method = mutate_text(r.method, rng);
        }
        if (const auto problem = certify_request_problem(r, 3)) throw InputError(problem->reason);
        // Accepted: what the certifier then computes.
        const nn::Matrix states =
            Eigen::Map<const nn::Matrix>(r.observations.data(), r.batch, r.observation_size);
        certify_states(policy, states, r.kind.empty() ? "kl" : r.kind,
                       bounds::method_from_string(r.method.empty() ? "crown" : r.method), r.eps);
      },
      14);
  expect_clean(c, "Certify request");
}

TEST(Fuzz, NetworkFiles) {
  const PolicySnapshot s = small_snapshot();
  const std::string valid = nn::network_to_json(s.policy).dump();
  ASSERT_NO_THROW(nn::parse_network_file(valid, "policy.json"));
  const Outcome o = fuzz(
      [&](Rng& rng) {
        const nn::NetworkFile f = nn::parse_network_file(mutate_text(valid, rng), "policy.json");
        f.network.predict(nn::Matrix::Zero(1, f.network.input_size()));
      },
      15);
  expect_clean(o, "network JSON");
}

TEST(Fuzz, CheckpointFiles) {
  const PolicySnapshot s = small_snapshot();
  algorithms::CheckpointTexts valid;
  valid.state =
      R"({"version": 3, "iteration": 3, "env_steps": 300, "env": "Hopper-v3", "algorithm": "ppo"})";
  valid.policy = nn::network_to_json(s.policy).dump();
  nn::NetworkFile value;
  value.network = *s.value;
  valid.value = nn::network_to_json(value).dump();
  valid.optimizer = R"({"policy": {"steps": 1, "m": [0.1], "v": [0.2]}})";
  ASSERT_NO_THROW(algorithms::parse_checkpoint(valid, "ckpt"));
  const Outcome o = fuzz(
      [&](Rng& rng) {
        algorithms::CheckpointTexts t = valid;
        switch (rng.uniform_int(4)) {
          case 0:
            t.state = mutate_text(t.state, rng);
            break;
          case 1:
            t.policy = mutate_text(t.policy, rng);
            break;
          case 2:
            t.value = mutate_text(*t.value, rng);
            break;
          default:
            t.optimizer = mutate_text(*t.optimizer, rng);
        }
        algorithms::parse_checkpoint(t, "ckpt");
      },
      16);
  expect_clean(o, "checkpoint files");
}

TEST(Fuzz, YamlConfigs) {
  const std::string valid =
      read_file(std::string(SA_RL_SOURCE_DIR) + "/config/sa_ppo_sgld/Hopper-v3.yaml");
  ASSERT_NO_THROW(algorithms::PpoConfig::from_config(ConfigNode::from_string(valid, "config")));
  const Outcome o = fuzz(
      [&](Rng& rng) {
        algorithms::PpoConfig::from_config(
            ConfigNode::from_string(mutate_text(valid, rng), "config"));
      },
      17);
  expect_clean(o, "YAML config");
}

}  // namespace
}  // namespace sa_rl::ros_bridge
