// rs_train: trains the Robust Sarsa critic Q_RS(s, a) of a frozen policy (the seed appendix's
// Algorithm 4) and saves it for the rs and rs_mad attacks; one critic serves many attack runs.

#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/robust_sarsa.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/cli.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/nn/network_json.h"

using namespace sa_rl;

namespace {

int run(int argc, char** argv) {
  CommandLine cli(
      "rs_train",
      "Trains a Robust Sarsa critic Q_RS(s, a) over [normalized state, action] from rollouts of\n"
      "the checkpoint's frozen policy: TD loss + lambda * max over the action ball of\n"
      "(Q(s, a') - Q(s, a))^2 (bounded by CROWN-IBP), eps ramped over the first half. Writes the\n"
      "critic (network JSON) atomically, and a report next to it (OUT.report.json).",
      {{"checkpoint", "DIR", "learner checkpoint directory with policy.json (required)"},
       {"env", "ENV", "task name; must be the checkpoint's (required)"},
       {"out", "FILE", "critic file to write (required)"},
       {"eps", "EPS", "action-ball radius, the reference's sarsa eps (default 0.05)"},
       {"lambda", "L", "weight of the robustness loss, lambda_RS (default 1)"},
       {"iterations", "N", "collection + training rounds (default 50)"},
       {"steps", "N", "env steps per round over 4 copies (default 2048)"},
       {"seed", "N", "seed of the rollouts and of the critic (default 0)"},
       {"deterministic", "", "collect with the policy's mean action instead of sampling"}});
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
  envs::make_env(env);  // an unknown task fails here, naming the registered ones
  const algorithms::Checkpoint checkpoint = algorithms::read_checkpoint(dir);
  if (!checkpoint.env.empty() && checkpoint.env != env)
    throw InputError("option --env " + env + ": the checkpoint was trained on " + checkpoint.env);
  // The output's directory before the training, so that a bad path loses no work.
  const std::filesystem::path out_dir = std::filesystem::absolute(out).parent_path();
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || access(out_dir.c_str(), W_OK) != 0)
    throw InputError("option --out " + out + ": cannot write in " + out_dir.string());
  const nn::NetworkFile& policy = checkpoint.policy.policy;
  if (!policy.observation_filter ||
      static_cast<int>(policy.log_std.size()) != policy.network.output_size())
    throw InputError(dir + "/policy.json: expected a Gaussian policy with an observation filter");
  const nn::ObservationFilter& filter = *policy.observation_filter;  // frozen by the reader
  algorithms::RobustSarsaReport report;
  const nn::Network q = algorithms::train_robust_sarsa(
      env, {policy.network, policy.log_std}, filter, c, static_cast<uint64_t>(seed), &report);
  nn::NetworkFile file;
  file.network = q;
  nn::save_network_file(out, file);
  const nlohmann::ordered_json summary = {{"checkpoint", dir},
                                          {"env", env},
                                          {"eps", c.eps},
                                          {"lambda", c.lambda},
                                          {"iterations", c.iterations},
                                          {"steps_per_iteration", c.steps_per_iteration},
                                          {"seed", seed},
                                          {"deterministic", c.deterministic},
                                          {"td_loss", report.td_loss},
                                          {"robust_loss", report.robust_loss},
                                          {"seconds", report.seconds}};
  write_file_atomically(out + ".report.json", summary.dump(1) + "\n");
  std::cout << "rs_train: TD loss " << report.td_loss.front() << " -> " << report.td_loss.back()
            << ", robustness bound " << report.robust_loss.back() << ", " << report.seconds
            << " s; wrote " << out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("rs_train", [&] { return run(argc, argv); });
}
