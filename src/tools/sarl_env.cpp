// sarl_env: runs episodes of a task with a zero or uniformly random policy and reports returns,
// lengths and speed; for image tasks (MinAtar) it also draws the first episode as a GIF and its
// first frame as a PNG.

#include <chrono>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "sa_rl/common/cli.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/envs/mujoco_env.h"
#include "sa_rl/envs/render_planes.h"

using namespace sa_rl;

namespace {

int run(int argc, char** argv) {
  std::string names;
  for (const std::string& n : envs::registered_envs()) names += (names.empty() ? "" : ", ") + n;
  CommandLine cli(
      "sarl_env", "Runs episodes of an environment with a fixed policy.\nEnvironments: " + names,
      {{"env", "NAME", "the task (required)"},
       {"policy", "zero|random",
        "all-zero actions, or uniform in the action range (default random)"},
       {"episodes", "N", "number of episodes (default 5)"},
       {"seed", "S", "seed of the first episode; episode k uses S + k (default 0)"},
       {"no-reset-noise", "", "start every episode exactly at the model's qpos0"},
       {"contact-forces", "on|off", "compute cfrc_ext with mj_rnePostConstraint (default on)"},
       {"sticky", "P", "MinAtar: probability that the previous action repeats (default 0.1)"},
       {"no-ramping", "", "MinAtar: keep the starting difficulty"},
       {"gif", "PATH", "image tasks: write the first episode as an animated GIF"},
       {"png", "PATH", "image tasks: write the first episode's first frame as a PNG"},
       {"cell", "PX", "pixels per cell of the pictures (default 16)"},
       {"json", "", "print one JSON object"}});
  if (!cli.parse(argc, argv)) return 0;
  const std::string name = cli.required("env");
  const std::string policy = cli.value("policy").value_or("random");
  if (policy != "zero" && policy != "random") {
    throw InputError("option --policy: expected zero or random, got '" + policy + "'");
  }
  const double episodes_d = cli.number("episodes", 5);
  if (episodes_d < 1 || episodes_d != static_cast<int>(episodes_d)) {
    throw InputError("option --episodes: expected a positive integer");
  }
  const double seed_d = cli.number("seed", 0);
  if (seed_d < 0 || seed_d != static_cast<double>(static_cast<uint64_t>(seed_d))) {
    throw InputError("option --seed: expected a non-negative integer");
  }
  envs::EnvOptions options;
  options.reset_noise_scale = cli.flag("no-reset-noise") ? 0.0 : 1.0;
  const std::string contact = cli.value("contact-forces").value_or("on");
  if (contact != "on" && contact != "off") {
    throw InputError("option --contact-forces: expected on or off, got '" + contact + "'");
  }
  options.contact_forces = contact == "on";
  options.sticky_action_prob = cli.number("sticky", 0.1);
  if (!(options.sticky_action_prob >= 0 && options.sticky_action_prob <= 1)) {
    throw InputError("option --sticky: expected a probability in [0, 1]");
  }
  options.difficulty_ramping = !cli.flag("no-ramping");
  const std::string gif_path = cli.value("gif").value_or("");
  const std::string png_path = cli.value("png").value_or("");
  const double cell_d = cli.number("cell", 16);
  if (cell_d < 2 || cell_d > 64 || cell_d != static_cast<int>(cell_d)) {
    throw InputError("option --cell: expected an integer in [2, 64]");
  }
  const int cell = static_cast<int>(cell_d);
  const int episodes = static_cast<int>(episodes_d);
  const uint64_t seed = static_cast<uint64_t>(seed_d);

  std::unique_ptr<envs::Env> env = envs::make_env(name, options);
  const envs::ImageShape shape = env->observation_shape();
  if ((!gif_path.empty() || !png_path.empty()) && !shape.is_image()) {
    throw InputError("options --gif and --png: " + name +
                     " has no image observation (image tasks: MinAtar/*)");
  }
  std::unique_ptr<GifEncoder> gif;
  const Eigen::VectorXd low = env->action_low(), high = env->action_high();
  Rng rng(seed ^ 0x5eedULL);
  double total_return = 0, total_length = 0;
  long steps = 0;
  std::vector<double> returns;
  std::vector<int> lengths;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < episodes; ++k) {
    const Eigen::VectorXd first = env->reset(seed + static_cast<uint64_t>(k));
    if (k == 0 && !png_path.empty()) write_png(png_path, envs::render_planes(first, shape, cell));
    if (k == 0 && !gif_path.empty()) {
      const RgbImage frame = envs::render_planes(first, shape, cell);
      gif = std::make_unique<GifEncoder>(frame.width, frame.height, 8,
                                         envs::plane_palette(shape.channels));
      gif->add_frame(frame);
    }
    double ret = 0;
    int length = 0;
    Eigen::VectorXd action = Eigen::VectorXd::Zero(env->action_size());
    for (;;) {
      if (policy == "random" && env->num_actions() > 0) {
        action(0) = static_cast<double>(rng.uniform_int(env->num_actions()));
      } else if (policy == "random") {
        for (int i = 0; i < action.size(); ++i) action(i) = rng.uniform(low(i), high(i));
      }
      const envs::StepResult r = env->step(action);
      if (k == 0 && gif) gif->add_frame(envs::render_planes(r.observation, shape, cell));
      ret += r.reward;
      ++length;
      if (r.terminated || r.truncated) break;
    }
    steps += length;
    returns.push_back(ret);
    lengths.push_back(length);
    total_return += ret;
    total_length += length;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (gif) gif->save(gif_path);
  if (cli.flag("json")) {
    nlohmann::ordered_json j;
    j["env"] = name;
    j["obs_dim"] = env->observation_size();
    j["act_dim"] = env->action_size();
    if (env->num_actions() > 0) j["num_actions"] = env->num_actions();
    if (const auto* task = dynamic_cast<const envs::MujocoEnv*>(env.get()))
      j["model_file"] = envs::model_path(options, task->spec().model_file);
    j["episodes"] = episodes;
    j["mean_return"] = total_return / episodes;
    j["mean_length"] = total_length / episodes;
    j["steps_per_s"] = steps / seconds;
    j["policy"] = policy;
    j["seed"] = seed;
    j["returns"] = returns;
    j["lengths"] = lengths;
    std::cout << j.dump() << "\n";
  } else {
    std::cout << name << ": obs " << env->observation_size() << ", act " << env->action_size()
              << ", policy " << policy << ", seed " << seed << "\n";
    for (int k = 0; k < episodes; ++k) {
      std::cout << "  episode " << k << ": return " << std::fixed << std::setprecision(3)
                << returns[k] << ", length " << lengths[k] << "\n";
    }
    std::cout << "mean return " << total_return / episodes << ", mean length "
              << total_length / episodes << ", " << std::setprecision(0) << steps / seconds
              << " steps/s\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("sarl_env", [&] { return run(argc, argv); });
}
