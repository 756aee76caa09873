#pragma once

// MinAtar's five games (kenjyoung/MinAtar 1.0.x rules, shared/specs/minatar_games.md) behind the
// one Env interface. Each game is a small class holding its rules and a public State (tests set
// up situations through it); MinAtarEnv owns what MinAtar's Environment wrapper owns: the random
// stream shared by sticky actions and the game, sticky actions, the action set, the time limit
// and the observation.

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sa_rl/envs/env.h"

namespace sa_rl::envs::minatar {

constexpr int kGrid = 10;
constexpr int kNumActions = 6;  // the full set: n, l, u, r, d, f
enum Action { kNoop = 0, kLeft = 1, kUp = 2, kRight = 3, kDown = 4, kFire = 5 };

// MT19937 with numpy RandomState's legacy transforms for rand() and randint(), so that draw
// order and distributions follow the reference (bit-exactness with numpy is not verified).
class GameRng {
 public:
  explicit GameRng(uint64_t seed = 0) { this->seed(seed); }
  void seed(uint64_t seed) { mt_.seed(static_cast<uint32_t>(seed ^ (seed >> 32))); }
  // Uniform in [0, 1) with 53 random bits.
  double rand();
  // Uniform integer in [lo, hi).
  int randint(int lo, int hi);

 private:
  std::mt19937 mt_;
};

// One step's planes, channel-major: plane c, row y, column x at c * 100 + y * 10 + x.
class Planes {
 public:
  explicit Planes(double* data) : data_(data) {}
  void set(int channel, int y, int x) { data_[(channel * kGrid + y) * kGrid + x] = 1.0; }

 private:
  double* data_;
};

class Game {
 public:
  virtual ~Game() = default;
  virtual const std::string& name() const = 0;  // "Breakout"
  virtual const std::vector<std::string>& channel_names() const = 0;
  int channels() const { return static_cast<int>(channel_names().size()); }
  // Full-set indices of the game's minimal action set.
  virtual const std::vector<int>& minimal_actions() const = 0;
  virtual void reset(GameRng& rng) = 0;
  // One step of the rules for a full-set action; returns the reward. A terminal game returns 0
  // and changes nothing.
  virtual double act(int action, GameRng& rng) = 0;
  virtual bool terminal() const = 0;
  // Writes the set cells of every plane into zeroed planes.
  virtual void observe(Planes planes) const = 0;
  // The ramp index of games that ramp difficulty, -1 for Breakout and Freeway.
  virtual int difficulty_ramp() const { return -1; }
};

class Breakout : public Game {
 public:
  struct State {
    int ball_x = 0, ball_y = 3, ball_dir = 2, last_x = 0, last_y = 3, pos = 4;
    bool bricks[kGrid][kGrid] = {};  // [y][x]
    bool strike = false, terminal = false;
  };
  const std::string& name() const override;
  const std::vector<std::string>& channel_names() const override;
  const std::vector<int>& minimal_actions() const override;
  void reset(GameRng& rng) override;
  double act(int action, GameRng& rng) override;
  bool terminal() const override { return state.terminal; }
  void observe(Planes planes) const override;
  State state;
};

class Freeway : public Game {
 public:
  static constexpr int kPlayerSpeed = 3, kTimeLimit = 2500;
  struct Car {
    int x = 0, y = 0, timer = 0, speed = 0;  // speed in +-{1..5}, the sign is the direction
  };
  struct State {
    int pos = 9, move_timer = kPlayerSpeed, terminate_timer = kTimeLimit;
    Car cars[8];
    bool terminal = false;
  };
  const std::string& name() const override;
  const std::vector<std::string>& channel_names() const override;
  const std::vector<int>& minimal_actions() const override;
  void reset(GameRng& rng) override;
  double act(int action, GameRng& rng) override;
  bool terminal() const override { return state.terminal; }
  void observe(Planes planes) const override;
  State state;

 private:
  void randomize_cars(GameRng& rng, bool place);
};

class Asterix : public Game {
 public:
  static constexpr int kRampInterval = 100, kInitSpawnSpeed = 10, kInitMoveInterval = 5;
  struct Entity {
    bool present = false;
    int x = 0, y = 0;
    bool moves_right = false, gold = false;
  };
  struct State {
    int player_x = 5, player_y = 5;
    Entity slots[8];  // slot k on row k + 1
    int spawn_speed = kInitSpawnSpeed, spawn_timer = kInitSpawnSpeed;
    int move_speed = kInitMoveInterval, move_timer = kInitMoveInterval;
    int ramp_timer = kRampInterval, ramp_index = 0;
    bool terminal = false;
  };
  explicit Asterix(bool ramping) : ramping_(ramping) {}
  const std::string& name() const override;
  const std::vector<std::string>& channel_names() const override;
  const std::vector<int>& minimal_actions() const override;
  void reset(GameRng& rng) override;
  double act(int action, GameRng& rng) override;
  bool terminal() const override { return state.terminal; }
  void observe(Planes planes) const override;
  int difficulty_ramp() const override { return state.ramp_index; }
  State state;

 private:
  double touch(Entity& e);
  bool ramping_;
};

class Seaquest : public Game {
 public:
  static constexpr int kMaxOxygen = 200, kInitSpawnSpeed = 20, kDiverSpawnSpeed = 30,
                       kInitMoveInterval = 5, kShotCoolDown = 5, kEnemyShotInterval = 10,
                       kDiverMoveInterval = 5;
  struct Bullet {
    int x = 0, y = 0;
    bool right = false;
  };
  struct Mover {  // fish, enemy sub (shot_timer used) or diver
    int x = 0, y = 0;
    bool right = false;
    int move_timer = 0, shot_timer = 0;
  };
  struct State {
    int sub_x = 5, sub_y = 0;
    bool facing_right = false;
    int oxygen = kMaxOxygen, diver_count = 0;
    // Insertion order, as the reference's lists.
    std::vector<Bullet> friendly_bullets, enemy_bullets;
    std::vector<Mover> fish, subs, divers;
    int enemy_spawn_speed = kInitSpawnSpeed, enemy_spawn_timer = kInitSpawnSpeed;
    int diver_spawn_timer = kDiverSpawnSpeed, move_speed = kInitMoveInterval;
    int ramp_index = 0, shot_timer = 0;
    bool surface = true, terminal = false;
  };
  explicit Seaquest(bool ramping) : ramping_(ramping) {}
  const std::string& name() const override;
  const std::vector<std::string>& channel_names() const override;
  const std::vector<int>& minimal_actions() const override;
  void reset(GameRng& rng) override;
  double act(int action, GameRng& rng) override;
  bool terminal() const override { return state.terminal; }
  void observe(Planes planes) const override;
  int difficulty_ramp() const override { return state.ramp_index; }
  State state;

 private:
  void spawn_enemy(GameRng& rng);
  void spawn_diver(GameRng& rng);
  bool on_player(int x, int y) const { return x == state.sub_x && y == state.sub_y; }
  double surface();
  // Moves fish or subs (newest first); subs also shoot.
  double move_enemies(std::vector<Mover>& enemies, bool shoot);
  bool ramping_;
};

class SpaceInvaders : public Game {
 public:
  static constexpr int kShotCoolDown = 5, kEnemyMoveInterval = 12, kEnemyShotInterval = 10;
  struct State {
    int pos = 5;
    bool aliens[kGrid][kGrid] = {}, friendly[kGrid][kGrid] = {}, enemy[kGrid][kGrid] = {};
    int alien_dir = -1, move_interval = kEnemyMoveInterval;
    int alien_move_timer = kEnemyMoveInterval, alien_shot_timer = kEnemyShotInterval;
    int shot_timer = 0, ramp_index = 0;
    bool terminal = false;
  };
  explicit SpaceInvaders(bool ramping) : ramping_(ramping) {}
  const std::string& name() const override;
  const std::vector<std::string>& channel_names() const override;
  const std::vector<int>& minimal_actions() const override;
  void reset(GameRng& rng) override;
  double act(int action, GameRng& rng) override;
  bool terminal() const override { return state.terminal; }
  void observe(Planes planes) const override;
  int difficulty_ramp() const override { return state.ramp_index; }
  State state;

 private:
  int alien_count() const;
  bool ramping_;
};

// "Breakout", "Freeway", "Asterix", "Seaquest", "SpaceInvaders"; InputError otherwise.
std::unique_ptr<Game> make_game(const std::string& name, bool ramping);
const std::vector<std::string>& game_names();

// MinAtar's Environment (1.0.13+ seeding) plus gym's action-set choice, as one Env: the action is
// one number, the index into the full (v0) or minimal (v1) set; the observation is the C planes
// of 10x10 cells in {0, 1}, channel-major. MinAtar registers no time limit; episodes here are
// truncated after EnvOptions::max_episode_steps (default 15,000 steps, the reference SA-DQN
// evaluation's cap), so a Seaquest agent that idles on the surface still ends.
class MinAtarEnv : public Env {
 public:
  MinAtarEnv(const std::string& game, bool minimal_actions, const EnvOptions& options);

  const std::string& name() const override { return name_; }
  int observation_size() const override { return game_->channels() * kGrid * kGrid; }
  int action_size() const override { return 1; }
  Eigen::VectorXd action_low() const override { return Eigen::VectorXd::Zero(1); }
  Eigen::VectorXd action_high() const override {
    return Eigen::VectorXd::Constant(1, num_actions() - 1);
  }
  int max_episode_steps() const override { return max_steps_; }
  const std::vector<std::string>& reward_term_names() const override;
  int num_actions() const override { return static_cast<int>(actions_.size()); }
  ImageShape observation_shape() const override { return {game_->channels(), kGrid, kGrid}; }

  // Seeds the stream shared by sticky draws and the game, then resets the game. The last action
  // carries over from the previous episode, as in MinAtar (its reset does not clear it).
  Eigen::VectorXd reset(uint64_t seed) override;
  StepResult step(const Eigen::VectorXd& action) override;

  Game& game() { return *game_; }
  const Game& game() const { return *game_; }
  Eigen::VectorXd observe() const;
  int last_action() const { return last_action_; }

 private:
  std::string name_;
  std::unique_ptr<Game> game_;
  std::vector<int> actions_;  // the set's full-set indices
  double sticky_prob_;
  int max_steps_;
  GameRng rng_;
  int last_action_ = kNoop;
  int steps_ = 0;
  bool started_ = false, done_ = false;
};

}  // namespace sa_rl::envs::minatar
