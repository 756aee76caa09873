#pragma once

// The MuJoCo base of every task: it owns the model and data, mj_step with frame skip, the
// optional mj_rnePostConstraint, reset noise, the time limit and the checks on actions and on
// the simulated state. A task is a small subclass that says what it observes, what it rewards and
// when it ends (src/envs/tasks.cpp).

#include <mujoco/mujoco.h>

#include "sa_rl/common/rng.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::envs {

// Where the MJCF file of a task is read from: options.model_dir, else $SA_RL_MODEL_DIR, else the
// package's models/.
std::string model_path(const EnvOptions& options, const std::string& file);

struct TaskSpec {
  std::string name;        // "Hopper-v3"
  std::string model_file;  // "hopper.xml"
  int frame_skip = 1;
  int max_episode_steps = 1000;
  int observation_size = 0;
  std::vector<std::string> reward_terms;
  bool observes_contact_forces = false;  // reads cfrc_ext
};

class MujocoEnv : public Env {
 public:
  MujocoEnv(TaskSpec spec, const EnvOptions& options);
  ~MujocoEnv() override;
  MujocoEnv(const MujocoEnv&) = delete;
  MujocoEnv& operator=(const MujocoEnv&) = delete;

  const std::string& name() const override { return spec_.name; }
  int observation_size() const override { return spec_.observation_size; }
  int action_size() const override { return model_->nu; }
  Eigen::VectorXd action_low() const override;
  Eigen::VectorXd action_high() const override;
  int max_episode_steps() const override { return spec_.max_episode_steps; }
  const std::vector<std::string>& reward_term_names() const override { return spec_.reward_terms; }
  Eigen::VectorXd simulator_state() const override;
  int simulator_state_size() const override { return model_->nq + model_->nv; }

  Eigen::VectorXd reset(uint64_t seed) override;
  StepResult step(const Eigen::VectorXd& action) override;

  // Gym's set_state: writes qpos and qvel, then mj_forward.
  void set_state(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel);
  Eigen::VectorXd observation() const;
  // The task's termination rule on the current state.
  virtual bool terminated() const = 0;

  double dt() const { return model_->opt.timestep * spec_.frame_skip; }
  const TaskSpec& spec() const { return spec_; }
  int elapsed_steps() const { return steps_; }
  const mjModel* model() const { return model_; }
  const mjData* data() const { return data_; }
  Eigen::Map<const Eigen::VectorXd> qpos() const { return {data_->qpos, model_->nq}; }
  Eigen::Map<const Eigen::VectorXd> qvel() const { return {data_->qvel, model_->nv}; }

 protected:
  // Sets qpos/qvel (qpos0 + noise by default: uniform in +-scale on both).
  virtual void reset_model(Rng& rng, double noise_scale) = 0;
  // Records what the reward needs from the state before the step (positions, distances).
  virtual void before_step() {}
  // Fills reward and terms after the step.
  virtual void compute_reward(const Eigen::VectorXd& action, StepResult& out) const = 0;
  virtual void observe(double* out) const = 0;

  // Helpers for reset_model.
  void add_uniform_qpos_noise(Rng& rng, double half_width);
  void add_uniform_qvel_noise(Rng& rng, double half_width);
  void add_normal_qvel_noise(Rng& rng, double stddev);
  mjData* mutable_data() { return data_; }
  // x of the centre of mass of all bodies (mass-weighted xipos).
  double center_of_mass_x() const;

 private:
  bool state_is_valid() const;
  void restore_initial_state();
  // MuJoCo's count of bad-state warnings; it resets the state itself when it raises one.
  int instability_warnings() const;

  TaskSpec spec_;
  EnvOptions options_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int steps_ = 0;
  bool done_ = true;
  Eigen::VectorXd last_observation_;
};

}  // namespace sa_rl::envs
