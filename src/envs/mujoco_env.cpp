#include "sa_rl/envs/mujoco_env.h"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <stdexcept>

#include "sa_rl/common/error.h"
#include "sa_rl/common/log.h"

#ifndef SA_RL_DEFAULT_MODEL_DIR
#define SA_RL_DEFAULT_MODEL_DIR "models"
#endif

namespace sa_rl::envs {

namespace {

// An installed package keeps its models beside its libraries: <prefix>/lib/libsa_rl_core.so and
// <prefix>/share/sa_rl/models. Empty when this library is not in such a tree (the devel space).
std::string installed_model_dir() {
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&installed_model_dir), &info) == 0 ||
      info.dli_fname == nullptr)
    return "";
  std::error_code ec;
  const std::filesystem::path lib = std::filesystem::canonical(info.dli_fname, ec);
  if (ec) return "";
  const std::filesystem::path dir = lib.parent_path().parent_path() / "share" / "sa_rl" / "models";
  return std::filesystem::is_directory(dir, ec) ? dir.string() : "";
}

}  // namespace

std::string model_path(const EnvOptions& options, const std::string& file) {
  std::string dir = options.model_dir;
  if (dir.empty()) {
    const char* env = std::getenv("SA_RL_MODEL_DIR");
    if (env != nullptr && *env != '\0') {
      dir = env;
    } else {
      static const std::string installed = installed_model_dir();
      dir = installed.empty() ? SA_RL_DEFAULT_MODEL_DIR : installed;
    }
  }
  return dir + "/" + file;
}

namespace {

// MuJoCo prints its warnings (e.g. unstable accelerations) to stdout, where they would corrupt
// a tool's JSON output; route them to the project's log instead.
void mujoco_warning(const char* message) {
  log_throttled(LogLevel::kWarning, std::string("mujoco.") + message,
                std::string("MuJoCo: ") + message);
}

}  // namespace

MujocoEnv::MujocoEnv(TaskSpec spec, const EnvOptions& options)
    : spec_(std::move(spec)), options_(options) {
  mju_user_warning = mujoco_warning;
  if (!(options.reset_noise_scale >= 0)) {
    throw InputError("reset_noise_scale: expected a number >= 0");
  }
  const std::string path = model_path(options, spec_.model_file);
  char error[1000] = "";
  model_ = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  if (model_ == nullptr) throw InputError(spec_.name + ": cannot load " + path + ": " + error);
  data_ = mj_makeData(model_);
  last_observation_ = Eigen::VectorXd::Zero(spec_.observation_size);
}

MujocoEnv::~MujocoEnv() {
  mj_deleteData(data_);
  mj_deleteModel(model_);
}

Eigen::VectorXd MujocoEnv::action_low() const {
  Eigen::VectorXd v(model_->nu);
  for (int i = 0; i < model_->nu; ++i) v(i) = model_->actuator_ctrlrange[2 * i];
  return v;
}

Eigen::VectorXd MujocoEnv::action_high() const {
  Eigen::VectorXd v(model_->nu);
  for (int i = 0; i < model_->nu; ++i) v(i) = model_->actuator_ctrlrange[2 * i + 1];
  return v;
}

Eigen::VectorXd MujocoEnv::observation() const {
  Eigen::VectorXd obs(spec_.observation_size);
  observe(obs.data());
  return obs;
}

void MujocoEnv::restore_initial_state() {
  // The part of mj_resetData that the next mj_forward/mj_step reads. mj_resetData itself also
  // clears all of mjData (3 MB with the default constraint buffers): 30 us per reset, a tenth
  // of a falling Hopper's episode. Test: a reset after an episode equals a fresh env, bit for bit.
  const mjModel* m = model_;
  mjData* d = data_;
  d->time = 0;
  mju_copy(d->qpos, m->qpos0, m->nq);
  mju_zero(d->qvel, m->nv);
  mju_zero(d->act, m->na);
  mju_zero(d->ctrl, m->nu);
  mju_zero(d->qacc_warmstart, m->nv);
  mju_zero(d->qfrc_applied, m->nv);
  mju_zero(d->xfrc_applied, 6 * m->nbody);
  for (int b = 0; b < m->nbody; ++b) {
    const int id = m->body_mocapid[b];
    if (id < 0) continue;
    mju_copy3(d->mocap_pos + 3 * id, m->body_pos + 3 * b);
    mju_copy4(d->mocap_quat + 4 * id, m->body_quat + 4 * b);
  }
  mju_zero(d->userdata, m->nuserdata);
  std::fill(std::begin(d->warning), std::end(d->warning), mjWarningStat{});
}

Eigen::VectorXd MujocoEnv::reset(uint64_t seed) {
  restore_initial_state();
  Rng rng(seed);
  reset_model(rng, options_.reset_noise_scale);
  mj_forward(model_, data_);
  steps_ = 0;
  done_ = false;
  last_observation_ = observation();
  return last_observation_;
}

Eigen::VectorXd MujocoEnv::simulator_state() const {
  Eigen::VectorXd state(model_->nq + model_->nv);
  state << qpos(), qvel();
  return state;
}

void MujocoEnv::set_state(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel) {
  if (qpos.size() != model_->nq || qvel.size() != model_->nv) {
    throw std::invalid_argument(spec_.name + ": set_state needs " + std::to_string(model_->nq) +
                                " qpos and " + std::to_string(model_->nv) + " qvel values");
  }
  Eigen::Map<Eigen::VectorXd>(data_->qpos, model_->nq) = qpos;
  Eigen::Map<Eigen::VectorXd>(data_->qvel, model_->nv) = qvel;
  mj_forward(model_, data_);
  done_ = false;
}

int MujocoEnv::instability_warnings() const {
  return data_->warning[mjWARN_BADQPOS].number + data_->warning[mjWARN_BADQVEL].number +
         data_->warning[mjWARN_BADQACC].number;
}

bool MujocoEnv::state_is_valid() const {
  for (int i = 0; i < model_->nq; ++i) {
    if (!std::isfinite(data_->qpos[i])) return false;
  }
  for (int i = 0; i < model_->nv; ++i) {
    if (!std::isfinite(data_->qvel[i])) return false;
  }
  return true;
}

StepResult MujocoEnv::step(const Eigen::VectorXd& action) {
  if (done_) throw std::logic_error(spec_.name + ": step() after the episode ended; call reset()");
  if (action.size() != model_->nu) {
    throw std::invalid_argument(spec_.name + ": action has " + std::to_string(action.size()) +
                                " entries, expected " + std::to_string(model_->nu));
  }
  for (int i = 0; i < model_->nu; ++i) {
    if (!std::isfinite(action(i))) {
      throw std::invalid_argument(spec_.name + ": action[" + std::to_string(i) + "] is not finite");
    }
  }
  before_step();
  // Raw action into ctrl: MuJoCo clamps limited actuators itself, control costs see the raw value.
  for (int i = 0; i < model_->nu; ++i) data_->ctrl[i] = action(i);
  const int bad_before = instability_warnings();
  for (int k = 0; k < spec_.frame_skip; ++k) mj_step(model_, data_);
  if (spec_.observes_contact_forces && options_.contact_forces) {
    mj_rnePostConstraint(model_, data_);
  }
  ++steps_;
  StepResult out;
  // MuJoCo resets the state itself when the accelerations blow up; either way the episode
  // cannot go on.
  if (!state_is_valid() || instability_warnings() != bad_before) {
    log_throttled(LogLevel::kWarning, "env.simulation_failed." + spec_.name,
                  spec_.name + ": simulation became unstable (NaN or divergent state) after " +
                      std::to_string(steps_) + " steps; episode truncated");
    out.observation = last_observation_;
    out.truncated = true;
    done_ = true;
    return out;
  }
  compute_reward(action, out);
  out.observation = observation();
  out.terminated = terminated();
  out.truncated = !out.terminated && steps_ >= spec_.max_episode_steps;
  done_ = out.terminated || out.truncated;
  last_observation_ = out.observation;
  return out;
}

void MujocoEnv::add_uniform_qpos_noise(Rng& rng, double half_width) {
  for (int i = 0; i < model_->nq; ++i) data_->qpos[i] += rng.uniform(-half_width, half_width);
}

void MujocoEnv::add_uniform_qvel_noise(Rng& rng, double half_width) {
  for (int i = 0; i < model_->nv; ++i) data_->qvel[i] += rng.uniform(-half_width, half_width);
}

void MujocoEnv::add_normal_qvel_noise(Rng& rng, double stddev) {
  for (int i = 0; i < model_->nv; ++i) data_->qvel[i] += stddev * rng.normal();
}

double MujocoEnv::center_of_mass_x() const {
  double mass = 0, moment = 0;
  for (int b = 0; b < model_->nbody; ++b) {
    mass += model_->body_mass[b];
    moment += model_->body_mass[b] * data_->xipos[3 * b];
  }
  return moment / mass;
}

}  // namespace sa_rl::envs
