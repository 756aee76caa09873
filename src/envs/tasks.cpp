// The seven Gym MuJoCo tasks (v3 semantics; InvertedPendulum and Reacher as v2), each a small
// class over MujocoEnv, and the registry table. Facts: shared/specs/gym_mujoco_envs.md.

#include <algorithm>
#include <cmath>

#include "builtin_envs.h"
#include "sa_rl/envs/mujoco_env.h"

namespace sa_rl::envs {
namespace {

double clip(double x, double lo, double hi) { return std::min(std::max(x, lo), hi); }

// Hopper and Walker2d: reward = forward velocity of qpos[0] + 1 - 1e-3 |a|^2; observation
// qpos[1:] then clip(qvel, -10, 10); reset noise uniform +-5e-3.
class PlanarWalker : public MujocoEnv {
 public:
  using MujocoEnv::MujocoEnv;

 protected:
  void reset_model(Rng& rng, double scale) override {
    add_uniform_qpos_noise(rng, 5e-3 * scale);
    add_uniform_qvel_noise(rng, 5e-3 * scale);
  }
  void before_step() override { x_before_ = data()->qpos[0]; }
  void compute_reward(const Eigen::VectorXd& action, StepResult& out) const override {
    out.terms[0] = (data()->qpos[0] - x_before_) / dt();
    out.terms[1] = 1.0;  // Gym pays the healthy bonus on every step, the terminal one included
    out.terms[2] = -1e-3 * action.squaredNorm();
    out.reward = out.terms[0] + out.terms[1] + out.terms[2];
  }
  void observe(double* out) const override {
    for (int i = 1; i < model()->nq; ++i) *out++ = data()->qpos[i];
    for (int i = 0; i < model()->nv; ++i) *out++ = clip(data()->qvel[i], -10, 10);
  }

 private:
  double x_before_ = 0;
};

const std::vector<std::string> kWalkerTerms = {"forward", "healthy", "ctrl_cost"};

class Hopper : public PlanarWalker {
 public:
  explicit Hopper(const EnvOptions& o)
      : PlanarWalker({"Hopper-v3", "hopper.xml", 4, 1000, 11, kWalkerTerms, false}, o) {}
  // Healthy iff qpos[2:] and qvel in (-100, 100), z > 0.7 and |pitch| < 0.2 (NaN fails all).
  bool terminated() const override {
    for (int i = 2; i < model()->nq; ++i) {
      if (!(std::abs(data()->qpos[i]) < 100)) return true;
    }
    for (int i = 0; i < model()->nv; ++i) {
      if (!(std::abs(data()->qvel[i]) < 100)) return true;
    }
    const double z = data()->qpos[1], pitch = data()->qpos[2];
    return !(z > 0.7 && pitch > -0.2 && pitch < 0.2);
  }
};

class Walker2d : public PlanarWalker {
 public:
  explicit Walker2d(const EnvOptions& o)
      : PlanarWalker({"Walker2d-v3", "walker2d.xml", 4, 1000, 17, kWalkerTerms, false}, o) {}
  bool terminated() const override {
    const double z = data()->qpos[1], angle = data()->qpos[2];
    return !(z > 0.8 && z < 2.0 && angle > -1.0 && angle < 1.0);
  }
};

class HalfCheetah : public MujocoEnv {
 public:
  explicit HalfCheetah(const EnvOptions& o)
      : MujocoEnv(
            {"HalfCheetah-v3", "half_cheetah.xml", 5, 1000, 17, {"forward", "ctrl_cost"}, false},
            o) {}
  bool terminated() const override { return false; }

 protected:
  void reset_model(Rng& rng, double scale) override {
    add_uniform_qpos_noise(rng, 0.1 * scale);
    add_normal_qvel_noise(rng, 0.1 * scale);
  }
  void before_step() override { x_before_ = data()->qpos[0]; }
  void compute_reward(const Eigen::VectorXd& action, StepResult& out) const override {
    out.terms[0] = (data()->qpos[0] - x_before_) / dt();
    out.terms[1] = -0.1 * action.squaredNorm();
    out.reward = out.terms[0] + out.terms[1];
  }
  void observe(double* out) const override {
    for (int i = 1; i < model()->nq; ++i) *out++ = data()->qpos[i];
    for (int i = 0; i < model()->nv; ++i) *out++ = data()->qvel[i];
  }

 private:
  double x_before_ = 0;
};

class Ant : public MujocoEnv {
 public:
  explicit Ant(const EnvOptions& o)
      : MujocoEnv({"Ant-v3",
                   "ant.xml",
                   5,
                   1000,
                   111,
                   {"forward", "healthy", "ctrl_cost", "contact_cost"},
                   true},
                  o),
        torso_(mj_name2id(model(), mjOBJ_BODY, "torso")) {}
  // Healthy iff the state is finite and 0.2 <= z <= 1.0 (inclusive).
  bool terminated() const override {
    for (int i = 0; i < model()->nq; ++i) {
      if (!std::isfinite(data()->qpos[i])) return true;
    }
    for (int i = 0; i < model()->nv; ++i) {
      if (!std::isfinite(data()->qvel[i])) return true;
    }
    const double z = data()->qpos[2];
    return !(z >= 0.2 && z <= 1.0);
  }

 protected:
  void reset_model(Rng& rng, double scale) override {
    add_uniform_qpos_noise(rng, 0.1 * scale);
    add_normal_qvel_noise(rng, 0.1 * scale);
  }
  // Gym's get_body_com is the body frame origin xpos, not the centre of mass.
  void before_step() override { x_before_ = data()->xpos[3 * torso_]; }
  void compute_reward(const Eigen::VectorXd& action, StepResult& out) const override {
    double contact = 0;
    for (int i = 0; i < 6 * model()->nbody; ++i) {
      const double f = clip(data()->cfrc_ext[i], -1, 1);
      contact += f * f;
    }
    out.terms[0] = (data()->xpos[3 * torso_] - x_before_) / dt();
    out.terms[1] = 1.0;
    out.terms[2] = -0.5 * action.squaredNorm();
    out.terms[3] = -5e-4 * contact;
    out.reward = out.terms[0] + out.terms[1] + out.terms[2] + out.terms[3];
  }
  // qpos[2:], qvel, clip(cfrc_ext, -1, 1) of every body (world included).
  void observe(double* out) const override {
    for (int i = 2; i < model()->nq; ++i) *out++ = data()->qpos[i];
    for (int i = 0; i < model()->nv; ++i) *out++ = data()->qvel[i];
    for (int i = 0; i < 6 * model()->nbody; ++i) *out++ = clip(data()->cfrc_ext[i], -1, 1);
  }

 private:
  int torso_;
  double x_before_ = 0;
};

class Humanoid : public MujocoEnv {
 public:
  explicit Humanoid(const EnvOptions& o)
      : MujocoEnv({"Humanoid-v3",
                   "humanoid.xml",
                   5,
                   1000,
                   376,
                   {"forward", "healthy", "ctrl_cost", "contact_cost"},
                   true},
                  o) {}
  bool terminated() const override {
    const double z = data()->qpos[2];
    return !(z > 1.0 && z < 2.0);
  }

 protected:
  void reset_model(Rng& rng, double scale) override {
    add_uniform_qpos_noise(rng, 1e-2 * scale);
    add_uniform_qvel_noise(rng, 1e-2 * scale);
  }
  void before_step() override { com_before_ = center_of_mass_x(); }
  void compute_reward(const Eigen::VectorXd&, StepResult& out) const override {
    double ctrl = 0, contact = 0;
    // The control cost reads data.ctrl, i.e. the raw action.
    for (int i = 0; i < model()->nu; ++i) ctrl += data()->ctrl[i] * data()->ctrl[i];
    for (int i = 0; i < 6 * model()->nbody; ++i)
      contact += data()->cfrc_ext[i] * data()->cfrc_ext[i];
    out.terms[0] = 1.25 * (center_of_mass_x() - com_before_) / dt();
    out.terms[1] = 5.0;
    out.terms[2] = -0.1 * ctrl;
    out.terms[3] = -std::min(5e-7 * contact, 10.0);
    out.reward = out.terms[0] + out.terms[1] + out.terms[2] + out.terms[3];
  }
  // qpos[2:] (22), qvel (23), cinert (140), cvel (84), qfrc_actuator (23), cfrc_ext (84).
  void observe(double* out) const override {
    const mjModel* m = model();
    const mjData* d = data();
    out = std::copy(d->qpos + 2, d->qpos + m->nq, out);
    out = std::copy(d->qvel, d->qvel + m->nv, out);
    out = std::copy(d->cinert, d->cinert + 10 * m->nbody, out);
    out = std::copy(d->cvel, d->cvel + 6 * m->nbody, out);
    out = std::copy(d->qfrc_actuator, d->qfrc_actuator + m->nv, out);
    std::copy(d->cfrc_ext, d->cfrc_ext + 6 * m->nbody, out);
  }

 private:
  double com_before_ = 0;
};

class InvertedPendulum : public MujocoEnv {
 public:
  explicit InvertedPendulum(const EnvOptions& o)
      : MujocoEnv({"InvertedPendulum-v2", "inverted_pendulum.xml", 2, 1000, 4, {"alive"}, false},
                  o) {}
  // Ends when the observation (qpos and qvel) is not finite or |angle| > 0.2.
  bool terminated() const override {
    const double* q = data()->qpos;
    const double* v = data()->qvel;
    const bool finite =
        std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(v[0]) && std::isfinite(v[1]);
    return !finite || !(std::abs(q[1]) <= 0.2);
  }

 protected:
  void reset_model(Rng& rng, double scale) override {
    add_uniform_qpos_noise(rng, 0.01 * scale);
    add_uniform_qvel_noise(rng, 0.01 * scale);
  }
  void compute_reward(const Eigen::VectorXd&, StepResult& out) const override {
    out.terms[0] = 1.0;
    out.reward = 1.0;
  }
  void observe(double* out) const override {
    out[0] = data()->qpos[0];
    out[1] = data()->qpos[1];
    out[2] = data()->qvel[0];
    out[3] = data()->qvel[1];
  }
};

class Reacher : public MujocoEnv {
 public:
  explicit Reacher(const EnvOptions& o)
      : MujocoEnv({"Reacher-v2", "reacher.xml", 2, 50, 11, {"distance", "ctrl_cost"}, false}, o),
        fingertip_(mj_name2id(model(), mjOBJ_BODY, "fingertip")),
        target_(mj_name2id(model(), mjOBJ_BODY, "target")) {}
  bool terminated() const override { return false; }

 protected:
  void reset_model(Rng& rng, double scale) override {
    add_uniform_qpos_noise(rng, 0.1 * scale);
    mjData* d = mutable_data();
    if (scale > 0) {
      double gx, gy;
      do {
        gx = rng.uniform(-0.2, 0.2);
        gy = rng.uniform(-0.2, 0.2);
      } while (!(std::hypot(gx, gy) < 0.2));
      d->qpos[2] = gx;
      d->qpos[3] = gy;
    }
    add_uniform_qvel_noise(rng, 0.005 * scale);
    d->qvel[2] = d->qvel[3] = 0;
  }
  // The distance is the one at the previous observation, before the step.
  void before_step() override { distance_before_ = fingertip_to_target().norm(); }
  void compute_reward(const Eigen::VectorXd& action, StepResult& out) const override {
    out.terms[0] = -distance_before_;
    out.terms[1] = -action.squaredNorm();
    out.reward = out.terms[0] + out.terms[1];
  }
  void observe(double* out) const override {
    const double* q = data()->qpos;
    out[0] = std::cos(q[0]);
    out[1] = std::cos(q[1]);
    out[2] = std::sin(q[0]);
    out[3] = std::sin(q[1]);
    out[4] = q[2];
    out[5] = q[3];
    out[6] = data()->qvel[0];
    out[7] = data()->qvel[1];
    const Eigen::Vector3d delta = fingertip_to_target();
    out[8] = delta(0);
    out[9] = delta(1);
    out[10] = delta(2);
  }

 private:
  Eigen::Vector3d fingertip_to_target() const {
    const double* x = data()->xpos;
    return {x[3 * fingertip_] - x[3 * target_], x[3 * fingertip_ + 1] - x[3 * target_ + 1],
            x[3 * fingertip_ + 2] - x[3 * target_ + 2]};
  }
  int fingertip_, target_;
  double distance_before_ = 0;
};

template <typename Task>
std::unique_ptr<Env> make(const EnvOptions& options) {
  return std::make_unique<Task>(options);
}

}  // namespace

std::vector<std::pair<std::string, EnvFactory>> mujoco_tasks() {
  return {
      {"Hopper-v3", make<Hopper>},           {"Walker2d-v3", make<Walker2d>},
      {"HalfCheetah-v3", make<HalfCheetah>}, {"Ant-v3", make<Ant>},
      {"Humanoid-v3", make<Humanoid>},       {"InvertedPendulum-v2", make<InvertedPendulum>},
      {"Reacher-v2", make<Reacher>},
  };
}

}  // namespace sa_rl::envs
