// Asterix (spec section 4): dodge enemies, collect gold; one entity per row, ramping speeds.

#include <algorithm>

#include "sa_rl/envs/minatar.h"

namespace sa_rl::envs::minatar {

const std::string& Asterix::name() const {
  static const std::string n = "Asterix";
  return n;
}

const std::vector<std::string>& Asterix::channel_names() const {
  static const std::vector<std::string> c = {"player", "enemy", "trail", "gold"};
  return c;
}

const std::vector<int>& Asterix::minimal_actions() const {
  static const std::vector<int> a = {kNoop, kLeft, kUp, kRight, kDown};
  return a;
}

void Asterix::reset(GameRng&) { state = State(); }

// An entity on the player's cell: gold is collected, an enemy ends the episode.
double Asterix::touch(Entity& e) {
  if (e.gold) {
    e.present = false;
    return 1;
  }
  state.terminal = true;
  return 0;
}

double Asterix::act(int action, GameRng& rng) {
  State& s = state;
  if (s.terminal) return 0;
  double reward = 0;
  if (s.spawn_timer == 0) {
    // Both draws are used even when every slot is taken.
    const bool right = rng.rand() < 0.5;
    const bool gold = rng.rand() < 1.0 / 3.0;
    std::vector<int> free;
    for (int k = 0; k < 8; ++k) {
      if (!s.slots[k].present) free.push_back(k);
    }
    if (!free.empty()) {
      const int slot = free[rng.randint(0, static_cast<int>(free.size()))];
      s.slots[slot] = {true, right ? 0 : kGrid - 1, slot + 1, right, gold};
    }
    s.spawn_timer = s.spawn_speed;
  }
  if (action == kLeft) s.player_x = std::max(0, s.player_x - 1);
  if (action == kRight) s.player_x = std::min(kGrid - 1, s.player_x + 1);
  if (action == kUp) s.player_y = std::max(1, s.player_y - 1);
  if (action == kDown) s.player_y = std::min(8, s.player_y + 1);

  for (Entity& e : s.slots) {
    if (e.present && e.x == s.player_x && e.y == s.player_y) reward += touch(e);
  }
  if (s.move_timer == 0) {
    s.move_timer = s.move_speed;
    for (Entity& e : s.slots) {
      if (!e.present) continue;
      e.x += e.moves_right ? 1 : -1;
      if (e.x < 0 || e.x > kGrid - 1) {
        e.present = false;
      } else if (e.x == s.player_x && e.y == s.player_y) {
        reward += touch(e);
      }
    }
  }
  --s.spawn_timer;
  --s.move_timer;
  if (ramping_ && (s.spawn_speed > 1 || s.move_speed > 1)) {
    if (s.ramp_timer >= 0) {
      --s.ramp_timer;
    } else {
      if (s.move_speed > 1 && s.ramp_index % 2 == 1) --s.move_speed;
      if (s.spawn_speed > 1) --s.spawn_speed;
      ++s.ramp_index;
      s.ramp_timer = kRampInterval;
    }
  }
  return reward;
}

void Asterix::observe(Planes planes) const {
  const State& s = state;
  planes.set(0, s.player_y, s.player_x);
  for (const Entity& e : s.slots) {
    if (!e.present) continue;
    planes.set(e.gold ? 3 : 1, e.y, e.x);
    const int back = e.moves_right ? e.x - 1 : e.x + 1;
    if (back >= 0 && back <= kGrid - 1) planes.set(2, e.y, back);
  }
}

}  // namespace sa_rl::envs::minatar
