// state_stats: the per-dimension mean and std of the states (and actions) a trained agent
// visits, as the SA-DDPG reference's `eval_ddpg.py states_statics` computes its data_config:
// deterministic episodes of the checkpoint's policy, every state and action pooled. The
// state_std is what SA-DDPG's regularizer, the attacks and the certificate scale eps by.

#include <cmath>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/off_policy.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/cli.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/vector_env.h"

using namespace sa_rl;

namespace {

std::string yaml_list(const std::vector<double>& v) {
  std::ostringstream s;
  s << std::setprecision(6) << "[";
  for (size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << "]";
  return s.str();
}

int run(int argc, char** argv) {
  CommandLine cli(
      "state_stats",
      "Runs deterministic episodes of a checkpoint's policy and prints the per-dimension\n"
      "mean and std of the raw states and of the actions (YAML keys state_mean,\n"
      "state_std, action_std: paste state_std and action_std into a DDPG config).",
      {{"checkpoint", "DIR", "a learner checkpoint directory (required)"},
       {"env", "ENV", "the task (default: the checkpoint's)"},
       {"episodes", "N", "episodes (default 50, the reference's evaluation count)"},
       {"seed", "S", "episode seeds (default 0)"},
       {"output", "FILE", "also write the YAML to FILE (atomically)"}});
  if (!cli.parse(argc, argv)) return 0;
  const std::string dir = cli.required("checkpoint");
  const double episodes_d = cli.number("episodes", 50), seed_d = cli.number("seed", 0);
  if (!(episodes_d >= 1) || episodes_d != std::floor(episodes_d) || episodes_d > 1e6)
    throw InputError("option --episodes: expected an integer in [1, 1000000]");
  if (!(seed_d >= 0) || seed_d != std::floor(seed_d))
    throw InputError("option --seed: expected an integer >= 0");
  const algorithms::Checkpoint cp = algorithms::read_checkpoint(dir);
  const std::string env_name = cli.value("env").value_or(cp.env);
  if (env_name.empty()) throw InputError("option --env: the checkpoint does not name its task");
  envs::VectorEnv env(env_name, 1, static_cast<uint64_t>(seed_d), 1);
  const nn::Network& policy = cp.policy.policy.network;
  if (policy.input_size() != env.observation_size() || policy.output_size() != env.action_size())
    throw InputError(dir + ": its policy does not fit " + env_name);
  const auto& filter = cp.policy.policy.observation_filter;
  const int episodes = static_cast<int>(episodes_d);
  const int obs = env.observation_size(), act = env.action_size();
  std::vector<double> s_sum(obs, 0), s_sq(obs, 0), a_sum(act, 0), a_sq(act, 0);
  long count = 0;
  nn::Matrix o = env.reset().cast<float>();
  double returns = 0;
  int done = 0;
  while (done < episodes) {
    const nn::Matrix seen = filter ? filter->normalize(o) : o;
    nn::Matrix a = policy.predict(seen);  // the Gaussian mean, or the deterministic actor
    for (int j = 0; j < obs; ++j) {
      s_sum[j] += o(0, j);
      s_sq[j] += static_cast<double>(o(0, j)) * o(0, j);
    }
    const envs::VectorStep st = env.step(a.cast<double>());
    // What the env applied: clipped to its bounds.
    const Eigen::VectorXd lo = env.env(0).action_low(), hi = env.env(0).action_high();
    for (int j = 0; j < act; ++j) {
      const double v = std::min(std::max(static_cast<double>(a(0, j)), lo(j)), hi(j));
      a_sum[j] += v;
      a_sq[j] += v * v;
    }
    ++count;
    for (const envs::FinishedEpisode& e : st.finished) {
      returns += e.episode_return;
      ++done;
    }
    o = st.observations.cast<float>();
  }
  auto stats = [&](const std::vector<double>& sum, const std::vector<double>& sq,
                   std::vector<double>* mean, std::vector<double>* sd) {
    for (size_t j = 0; j < sum.size(); ++j) {
      const double m = sum[j] / count;
      mean->push_back(m);
      sd->push_back(std::sqrt(std::max(0.0, sq[j] / count - m * m)));
    }
  };
  std::vector<double> s_mean, s_std, a_mean, a_std;
  stats(s_sum, s_sq, &s_mean, &s_std);
  stats(a_sum, a_sq, &a_mean, &a_std);
  std::ostringstream y;
  y << "# state_stats --checkpoint " << dir << " --env " << env_name << " --episodes " << episodes
    << " --seed " << static_cast<long>(seed_d) << ": " << count << " states, mean return "
    << std::setprecision(6) << returns / episodes << "\n"
    << "state_mean: " << yaml_list(s_mean) << "\n"
    << "state_std: " << yaml_list(s_std) << "\n"
    << "action_std: " << yaml_list(a_std) << "\n";
  if (auto path = cli.value("output")) write_file_atomically(*path, y.str());
  std::cout << y.str();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("state_stats", [&] { return run(argc, argv); });
}
