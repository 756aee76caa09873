// rs_train: trains the Robust Sarsa critic Q_RS(s, a) of a frozen policy (the seed appendix's
// Algorithm 4) and saves it for the rs and rs_mad attacks; one critic serves many attack runs.

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/robust_sarsa.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/cli.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/nn/network_json.h"

using namespace sa_rl;

namespace {

// DDPG: the SA-DDPG reference's Robust Sarsa (policy evaluation of the deterministic actor).
int train_deterministic(const CommandLine& cli, const algorithms::Checkpoint& checkpoint,
                        const std::string& env, const std::string& out,
                        const algorithms::RobustSarsaConfig& common, uint64_t seed) {
  algorithms::DeterministicSarsaConfig c;
  c.action_eps = common.eps;
  c.lambda = common.lambda;
  auto count = [&](const char* name, double fallback) {
    const double v = cli.number(name, fallback);
    if (!(v >= 0) || v != std::floor(v) || v > 1e9)
      throw InputError(std::string("option --") + name + ": expected an integer >= 0");
    return v;
  };
  c.sample_size = static_cast<int64_t>(count("sample-size", 100000));
  c.updates = static_cast<int>(count("updates", 30000));
  c.wait_updates = static_cast<int>(count("wait", 10000));
  c.ramp_updates = static_cast<int>(count("ramp", 10000));
  c.learning_rate = cli.number("lr", 1e-3);
  if (c.sample_size < 1 || c.updates < 1)
    throw InputError("options --sample-size and --updates: expected integers >= 1");
  if (!(c.learning_rate > 0) || !(c.learning_rate < 1))
    throw InputError("option --lr: expected a number in (0, 1)");
  const nn::NetworkFile& policy = checkpoint.policy.policy;
  c.action_scale = policy.action_scale;
  if (auto stats = cli.value("state-stats")) {
    const ConfigNode node = ConfigNode::load_file(*stats);
    const ConfigNode list = node["action_std"].as_sequence();
    if (static_cast<int>(list.size()) != policy.network.output_size())
      node["action_std"].fail("expected " + std::to_string(policy.network.output_size()) +
                              " values");
    c.action_scale.clear();
    for (size_t i = 0; i < list.size(); ++i)
      c.action_scale.push_back(static_cast<float>(std::max(1e-6, list[i].as_double())));
  }
  c.noise = checkpoint.policy.exploration;
  algorithms::RobustSarsaReport report;
  const nn::Network q =
      algorithms::train_robust_sarsa_deterministic(env, policy.network, c, seed, &report);
  nn::NetworkFile file;
  file.network = q;
  nn::save_network_file(out, file);
  const nlohmann::ordered_json summary = {{"checkpoint", cli.required("checkpoint")},
                                          {"env", env},
                                          {"policy", "deterministic"},
                                          {"action_eps", c.action_eps},
                                          {"lambda", c.lambda},
                                          {"action_scale", c.action_scale},
                                          {"sample_size", c.sample_size},
                                          {"updates", c.updates},
                                          {"lr", c.learning_rate},
                                          {"wait", c.wait_updates},
                                          {"ramp", c.ramp_updates},
                                          {"seed", seed},
                                          {"td_loss", report.td_loss},
                                          {"robust_loss", report.robust_loss},
                                          {"seconds", report.seconds}};
  write_file_atomically(out + ".report.json", summary.dump(1) + "\n");
  std::cout << "rs_train: TD loss " << report.td_loss.front() << " -> " << report.td_loss.back()
            << ", Q bound width " << report.robust_loss.back() << ", " << report.seconds
            << " s; wrote " << out << "\n";
  return 0;
}

void write_report(const std::string& critic, const std::string& checkpoint, const std::string& env,
                  double eps, double lambda, const algorithms::RobustSarsaConfig& c, double seed,
                  const algorithms::RobustSarsaReport& report) {
  const nlohmann::ordered_json summary = {{"checkpoint", checkpoint},
                                          {"env", env},
                                          {"eps", eps},
                                          {"lambda", lambda},
                                          {"iterations", c.iterations},
                                          {"steps_per_iteration", c.steps_per_iteration},
                                          {"seed", seed},
                                          {"deterministic", c.deterministic},
                                          {"td_loss", report.td_loss},
                                          {"robust_loss", report.robust_loss},
                                          {"seconds", report.seconds}};
  write_file_atomically(critic + ".report.json", summary.dump(1) + "\n");
}

// The sweep's name of a grid critic: numbers as Python's "%g" writes them.
std::string grid_critic_name(const algorithms::RobustSarsaGridPoint& g) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "critic_eps%g_lambda%g.json", g.eps, g.lambda);
  return buf;
}

// "E:L,E:L,...": every E and L a number >= 0.
std::vector<algorithms::RobustSarsaGridPoint> parse_grid(const std::string& text) {
  std::vector<algorithms::RobustSarsaGridPoint> grid;
  const auto bad = [&](const std::string& why) {
    return InputError("option --grid " + text + ": " + why +
                      " (expected EPS:LAMBDA[,EPS:LAMBDA...], numbers >= 0)");
  };
  size_t begin = 0;
  while (begin <= text.size()) {
    const size_t end = std::min(text.find(',', begin), text.size());
    const std::string item = text.substr(begin, end - begin);
    const size_t colon = item.find(':');
    if (colon == std::string::npos) throw bad("'" + item + "' has no ':'");
    algorithms::RobustSarsaGridPoint g;
    try {
      size_t used = 0;
      g.eps = std::stod(item.substr(0, colon), &used);
      if (used != colon) throw bad("'" + item + "'");
      const std::string l = item.substr(colon + 1);
      g.lambda = std::stod(l, &used);
      if (used != l.size()) throw bad("'" + item + "'");
    } catch (const std::logic_error&) {
      throw bad("'" + item + "' is not two numbers");
    }
    if (!(g.eps >= 0) || !(g.lambda >= 0) || !std::isfinite(g.eps) || !std::isfinite(g.lambda))
      throw bad("'" + item + "' has a negative or infinite number");
    grid.push_back(g);
    begin = end + 1;
  }
  return grid;
}

int run(int argc, char** argv) {
  CommandLine cli(
      "rs_train",
      "Trains a Robust Sarsa critic Q_RS(s, a) over [normalized state, action] from rollouts of\n"
      "the checkpoint's frozen policy: TD loss + lambda * max over the action ball of\n"
      "(Q(s, a') - Q(s, a))^2 (bounded by CROWN-IBP), eps ramped over the first half. Writes the\n"
      "critic (network JSON) atomically, and a report next to it (OUT.report.json).\n"
      "A deterministic (DDPG) checkpoint gets the SA-DDPG reference's version: --sample-size\n"
      "steps of the actor with its OU noise, --updates critic steps on 0.5 TD^2 + lambda * the\n"
      "width of Q over actions +- eps * action_std (eps ramped after --wait over --ramp).",
      {{"checkpoint", "DIR", "learner checkpoint directory with policy.json (required)"},
       {"env", "ENV", "task name; must be the checkpoint's (required)"},
       {"out", "FILE", "critic file to write (required)"},
       {"eps", "EPS", "action-ball radius, the reference's sarsa eps (default 0.05)"},
       {"lambda", "L", "weight of the robustness loss, lambda_RS (default 1)"},
       {"iterations", "N", "collection + training rounds (default 50)"},
       {"steps", "N", "env steps per round over 4 copies (default 2048)"},
       {"seed", "N", "seed of the rollouts and of the critic (default 0)"},
       {"deterministic", "", "collect with the policy's mean action instead of sampling"},
       {"sample-size", "N", "deterministic (DDPG) policies: env steps collected (default 100000)"},
       {"updates", "N", "deterministic policies: critic updates (default 30000; Ant: 60000)"},
       {"lr", "LR",
        "deterministic policies: the critic's learning rate, the training's (default 1e-3)"},
       {"wait", "N", "deterministic policies: updates before the action eps ramps (default 10000)"},
       {"ramp", "N", "deterministic policies: updates of the ramp (default 10000)"},
       {"state-stats", "FILE",
        "deterministic policies: a YAML with action_std (state_stats'"
        " output) when policy.json has no action_scale"},
       {"grid", "E:L,...",
        "Gaussian policies: one critic per sarsa eps E and lambda L, on rollouts collected once\n"
        "(each equals the critic trained alone with that eps, lambda and --seed); --out is then a\n"
        "directory, each critic OUT/critic_eps<E>_lambda<L>.json with its report"},
       {"threads", "N", "--grid: critics updated at once (default 1)"}});
  if (!cli.parse(argc, argv)) return 0;
  const std::string dir = cli.required("checkpoint"), env = cli.required("env"),
                    out = cli.required("out");
  algorithms::RobustSarsaConfig c;
  c.eps = cli.number("eps", 0.05);
  c.lambda = cli.number("lambda", 1.0);
  c.iterations = static_cast<int>(cli.number("iterations", 50));
  c.steps_per_iteration = static_cast<int>(cli.number("steps", 2048));
  c.deterministic = cli.flag("deterministic");
  const double seed = cli.number("seed", 0);
  if (!(c.eps >= 0)) throw InputError("option --eps: expected a number >= 0");
  if (!(c.lambda >= 0)) throw InputError("option --lambda: expected a number >= 0");
  if (c.iterations < 1) throw InputError("option --iterations: expected an integer >= 1");
  if (c.steps_per_iteration < 64 || c.steps_per_iteration % c.envs != 0)
    throw InputError("option --steps: expected a multiple of 4, >= 64");
  if (!(seed >= 0)) throw InputError("option --seed: expected an integer >= 0");
  std::optional<std::vector<algorithms::RobustSarsaGridPoint>> grid;
  if (auto g = cli.value("grid")) {
    if (cli.value("eps") || cli.value("lambda"))
      throw InputError("option --grid: names eps and lambda itself; drop --eps and --lambda");
    grid = parse_grid(*g);
  }
  const double threads_d = cli.number("threads", 1);
  if (!(threads_d >= 1) || threads_d != std::floor(threads_d) || threads_d > 256)
    throw InputError("option --threads: expected an integer in [1, 256]");
  const int threads = static_cast<int>(threads_d);
  envs::make_env(env);  // an unknown task fails here, naming the registered ones
  const algorithms::Checkpoint checkpoint = algorithms::read_checkpoint(dir);
  if (!checkpoint.env.empty() && checkpoint.env != env)
    throw InputError("option --env " + env + ": the checkpoint was trained on " + checkpoint.env);
  // The output's directory before the training, so that a bad path loses no work.
  const std::filesystem::path out_dir =
      grid ? std::filesystem::absolute(out) : std::filesystem::absolute(out).parent_path();
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || access(out_dir.c_str(), W_OK) != 0)
    throw InputError("option --out " + out + ": cannot write in " + out_dir.string());
  const nn::NetworkFile& policy = checkpoint.policy.policy;
  if (algorithms::is_deterministic(checkpoint.policy)) {
    if (grid) throw InputError("option --grid: for Gaussian (PPO) policies only");
    return train_deterministic(cli, checkpoint, env, out, c, static_cast<uint64_t>(seed));
  }
  if (!policy.observation_filter ||
      static_cast<int>(policy.log_std.size()) != policy.output_size())
    throw InputError(dir + "/policy.json: expected a Gaussian policy with an observation filter");
  const nn::ObservationFilter& filter = *policy.observation_filter;  // frozen by the reader
  // A recurrent policy (ppo_lstm) acts with each env copy's LSTM state, as its actors did.
  const algorithms::SarsaPolicy sarsa_policy =
      policy.recurrent
          ? algorithms::SarsaPolicy(algorithms::RecurrentGaussianPolicy{*policy.recurrent,
                                                                        policy.log_std})
          : algorithms::SarsaPolicy(policy.network, policy.log_std);
  if (grid) {
    std::vector<algorithms::RobustSarsaReport> reports;
    const std::vector<nn::Network> critics =
        algorithms::train_robust_sarsa_grid(env, sarsa_policy, filter, c, *grid,
                                            static_cast<uint64_t>(seed), threads, &reports);
    for (size_t g = 0; g < critics.size(); ++g) {
      const std::string path = out + "/" + grid_critic_name((*grid)[g]);
      nn::NetworkFile file;
      file.network = critics[g];
      nn::save_network_file(path, file);
      write_report(path, dir, env, (*grid)[g].eps, (*grid)[g].lambda, c, seed, reports[g]);
    }
    std::cout << "rs_train: " << critics.size() << " critics on " << threads << " threads, "
              << reports.front().seconds << " s; wrote " << out << "\n";
    return 0;
  }
  algorithms::RobustSarsaReport report;
  const nn::Network q = algorithms::train_robust_sarsa(
      env, sarsa_policy, filter, c, static_cast<uint64_t>(seed), &report);
  nn::NetworkFile file;
  file.network = q;
  nn::save_network_file(out, file);
  write_report(out, dir, env, c.eps, c.lambda, c, seed, report);
  std::cout << "rs_train: TD loss " << report.td_loss.front() << " -> " << report.td_loss.back()
            << ", robustness bound " << report.robust_loss.back() << ", " << report.seconds
            << " s; wrote " << out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("rs_train", [&] { return run(argc, argv); });
}
