#pragma once

// The one environment interface of sa_rl, and the registry of tasks by name.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace sa_rl::envs {

constexpr int kMaxRewardTerms = 4;

struct StepResult {
  Eigen::VectorXd observation;
  double reward = 0;
  bool terminated = false;  // the task's own end (fell over, ...)
  bool truncated = false;   // time limit or a failed simulation
  // The named parts of `reward` (their sum), in the order of Env::reward_term_names().
  std::array<double, kMaxRewardTerms> terms{};
};

// The layout of an image observation: channels x height x width, channel-major.
struct ImageShape {
  int channels = 0, height = 0, width = 0;
  bool is_image() const { return channels > 0; }
};

class Env {
 public:
  virtual ~Env() = default;

  virtual const std::string& name() const = 0;
  virtual int observation_size() const = 0;
  virtual int action_size() const = 0;
  virtual Eigen::VectorXd action_low() const = 0;
  virtual Eigen::VectorXd action_high() const = 0;
  virtual int max_episode_steps() const = 0;
  virtual const std::vector<std::string>& reward_term_names() const = 0;
  // Discrete tasks: the number of actions, and the action is one number, the action's index
  // (action_size() 1, bounds 0 and n - 1). 0 for continuous tasks.
  virtual int num_actions() const { return 0; }
  // Image tasks: the observation's layout; an all-zero shape for flat observations.
  virtual ImageShape observation_shape() const { return {}; }
  // What a renderer needs to draw the current state exactly (MuJoCo tasks: qpos then qvel);
  // empty where the observation is the picture (MinAtar).
  virtual Eigen::VectorXd simulator_state() const { return {}; }
  virtual int simulator_state_size() const { return 0; }

  // Starts an episode; the same seed gives the same initial state.
  virtual Eigen::VectorXd reset(uint64_t seed) = 0;
  // Throws std::invalid_argument for a wrong-sized or non-finite action, std::logic_error if
  // the episode has ended (reset first).
  virtual StepResult step(const Eigen::VectorXd& action) = 0;
};

struct EnvOptions {
  // Directory of the MJCF files; empty: $SA_RL_MODEL_DIR, else the package's models/.
  std::string model_dir;
  // Compute cfrc_ext with mj_rnePostConstraint after each step (Ant, Humanoid): the pinned-Gym
  // semantics. Off reproduces mujoco-py 2.x runs, where those observations are zero.
  bool contact_forces = true;
  // Multiplies every task's reset noise; 0 starts exactly from the model's qpos0 (Reacher's goal
  // included), as in the spec's deterministic rollouts.
  double reset_noise_scale = 1.0;
  // MinAtar games: probability that the previous action repeats (MinAtar's default 0.1), its
  // difficulty ramping, and the time limit (0: the task's own, 15,000 steps).
  double sticky_action_prob = 0.1;
  bool difficulty_ramping = true;
  int max_episode_steps = 0;
};

using EnvFactory = std::function<std::unique_ptr<Env>(const EnvOptions&)>;

// Names of the registered tasks, in registration order.
std::vector<std::string> registered_envs();
// Throws InputError naming the valid tasks for an unknown name.
std::unique_ptr<Env> make_env(const std::string& name, const EnvOptions& options = {});

}  // namespace sa_rl::envs
