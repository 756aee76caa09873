// MinAtar's random stream, the game factory, and the Env wrapper registered as
// MinAtar/<Game>-v0 (full action set) and MinAtar/<Game>-v1 (minimal set), as gym names them.

#include <cmath>

#include "../builtin_envs.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/minatar.h"

namespace sa_rl::envs::minatar {

double GameRng::rand() {
  const uint32_t a = mt_() >> 5, b = mt_() >> 6;
  return (a * 67108864.0 + b) / 9007199254740992.0;
}

int GameRng::randint(int lo, int hi) {
  const uint32_t range = static_cast<uint32_t>(hi - lo - 1);
  if (range == 0) return lo;
  uint32_t mask = range;
  for (int shift = 1; shift < 32; shift *= 2) mask |= mask >> shift;
  uint32_t v;
  do {
    v = mt_() & mask;
  } while (v > range);
  return lo + static_cast<int>(v);
}

const std::vector<std::string>& game_names() {
  static const std::vector<std::string> names = {"Asterix", "Breakout", "Freeway", "Seaquest",
                                                 "SpaceInvaders"};
  return names;
}

std::unique_ptr<Game> make_game(const std::string& name, bool ramping) {
  if (name == "Asterix") return std::make_unique<Asterix>(ramping);
  if (name == "Breakout") return std::make_unique<Breakout>();
  if (name == "Freeway") return std::make_unique<Freeway>();
  if (name == "Seaquest") return std::make_unique<Seaquest>(ramping);
  if (name == "SpaceInvaders") return std::make_unique<SpaceInvaders>(ramping);
  throw InputError("unknown MinAtar game '" + name +
                   "' (games: Asterix, Breakout, Freeway, Seaquest, SpaceInvaders)");
}

MinAtarEnv::MinAtarEnv(const std::string& game, bool minimal_actions, const EnvOptions& options)
    : name_("MinAtar/" + game + (minimal_actions ? "-v1" : "-v0")),
      game_(make_game(game, options.difficulty_ramping)),
      sticky_prob_(options.sticky_action_prob),
      max_steps_(options.max_episode_steps > 0 ? options.max_episode_steps : 15000) {
  if (!(sticky_prob_ >= 0 && sticky_prob_ <= 1)) {
    throw InputError("sticky_action_prob: expected a number in [0, 1], got " +
                     std::to_string(sticky_prob_));
  }
  if (minimal_actions) {
    actions_ = game_->minimal_actions();
  } else {
    for (int a = 0; a < kNumActions; ++a) actions_.push_back(a);
  }
}

const std::vector<std::string>& MinAtarEnv::reward_term_names() const {
  static const std::vector<std::string> terms = {"score"};
  return terms;
}

Eigen::VectorXd MinAtarEnv::observe() const {
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(observation_size());
  game_->observe(Planes(obs.data()));
  return obs;
}

Eigen::VectorXd MinAtarEnv::reset(uint64_t seed) {
  rng_.seed(seed);
  game_->reset(rng_);
  steps_ = 0;
  started_ = true;
  done_ = false;
  return observe();
}

StepResult MinAtarEnv::step(const Eigen::VectorXd& action) {
  if (action.size() != 1) {
    throw std::invalid_argument(name_ + ": expected 1 action index, got " +
                                std::to_string(action.size()) + " numbers");
  }
  const double index = action(0);
  if (!(index >= 0 && index < num_actions()) || index != std::floor(index)) {
    throw std::invalid_argument(name_ + ": action must be an integer in [0, " +
                                std::to_string(num_actions() - 1) + "], got " +
                                std::to_string(index));
  }
  if (!started_ || done_) throw std::logic_error(name_ + ": step after the episode ended");
  int a = actions_[static_cast<int>(index)];
  // The draw is made on every step, sticky or not, as MinAtar's wrapper does.
  if (rng_.rand() < sticky_prob_) a = last_action_;
  last_action_ = a;
  StepResult out;
  out.reward = game_->act(a, rng_);
  out.terms[0] = out.reward;
  ++steps_;
  out.terminated = game_->terminal();
  out.truncated = !out.terminated && steps_ >= max_steps_;
  done_ = out.terminated || out.truncated;
  out.observation = observe();
  return out;
}

}  // namespace sa_rl::envs::minatar

namespace sa_rl::envs {

std::vector<std::pair<std::string, EnvFactory>> minatar_tasks() {
  std::vector<std::pair<std::string, EnvFactory>> tasks;
  for (const std::string& game : minatar::game_names()) {
    for (const bool minimal : {false, true}) {
      tasks.emplace_back("MinAtar/" + game + (minimal ? "-v1" : "-v0"),
                         [game, minimal](const EnvOptions& o) -> std::unique_ptr<Env> {
                           return std::make_unique<minatar::MinAtarEnv>(game, minimal, o);
                         });
    }
  }
  return tasks;
}

}  // namespace sa_rl::envs
