// Seaquest (spec section 5): shoot fish and subs, rescue divers, surface for oxygen. The lists
// are walked newest first and searched oldest first, as the reference does.

#include <algorithm>

#include "sa_rl/envs/minatar.h"

namespace sa_rl::envs::minatar {

const std::string& Seaquest::name() const {
  static const std::string n = "Seaquest";
  return n;
}

const std::vector<std::string>& Seaquest::channel_names() const {
  // The reference's spelling of the two gauges.
  static const std::vector<std::string> c = {
      "sub_front",  "sub_back",  "friendly_bullet", "trail",       "enemy_bullet",
      "enemy_fish", "enemy_sub", "oxygen_guage",    "diver_guage", "diver"};
  return c;
}

const std::vector<int>& Seaquest::minimal_actions() const {
  static const std::vector<int> a = {kNoop, kLeft, kUp, kRight, kDown, kFire};
  return a;
}

void Seaquest::reset(GameRng&) { state = State(); }

void Seaquest::spawn_enemy(GameRng& rng) {
  State& s = state;
  const bool right = rng.rand() < 0.5;
  const bool is_sub = rng.rand() < 1.0 / 3.0;
  const int y = rng.randint(1, 9);
  const auto opposite = [&](const Mover& m) { return m.y == y && m.right != right; };
  if (std::any_of(s.subs.begin(), s.subs.end(), opposite) ||
      std::any_of(s.fish.begin(), s.fish.end(), opposite)) {
    return;
  }
  Mover m{right ? 0 : kGrid - 1, y, right, s.move_speed, kEnemyShotInterval};
  (is_sub ? s.subs : s.fish).push_back(m);
}

void Seaquest::spawn_diver(GameRng& rng) {
  const bool right = rng.rand() < 0.5;
  const int y = rng.randint(1, 9);
  state.divers.push_back({right ? 0 : kGrid - 1, y, right, kDiverMoveInterval, 0});
}

double Seaquest::surface() {
  State& s = state;
  s.surface = true;
  double reward = 0;
  if (s.diver_count == 6) {
    s.diver_count = 0;
    reward = s.oxygen * 10 / kMaxOxygen;
  }
  s.oxygen = kMaxOxygen;
  --s.diver_count;  // unconditionally: after a 6-diver surfacing the count is -1
  if (ramping_ && (s.enemy_spawn_speed > 1 || s.move_speed > 2)) {
    if (s.move_speed > 2 && s.ramp_index % 2 == 1) --s.move_speed;
    if (s.enemy_spawn_speed > 1) --s.enemy_spawn_speed;
    ++s.ramp_index;
  }
  return reward;
}

double Seaquest::move_enemies(std::vector<Mover>& enemies, bool shoot) {
  State& s = state;
  double reward = 0;
  for (int i = static_cast<int>(enemies.size()) - 1; i >= 0; --i) {
    Mover& m = enemies[i];
    if (on_player(m.x, m.y)) s.terminal = true;
    bool removed = false;
    if (m.move_timer == 0) {
      m.move_timer = s.move_speed;
      m.x += m.right ? 1 : -1;
      if (m.x < 0 || m.x > kGrid - 1) {
        removed = true;
      } else if (on_player(m.x, m.y)) {
        s.terminal = true;
      } else {
        auto& bullets = s.friendly_bullets;
        const auto hit = std::find_if(bullets.begin(), bullets.end(),
                                      [&](const Bullet& b) { return b.x == m.x && b.y == m.y; });
        if (hit != bullets.end()) {
          bullets.erase(hit);
          reward += 1;
          removed = true;
        }
      }
    } else {
      --m.move_timer;
    }
    // A sub fires even in the step it was destroyed or left the board.
    if (shoot) {
      if (m.shot_timer == 0) {
        m.shot_timer = kEnemyShotInterval;
        s.enemy_bullets.push_back({m.x, m.y, m.right});
      } else {
        --m.shot_timer;
      }
    }
    if (removed) enemies.erase(enemies.begin() + i);
  }
  return reward;
}

double Seaquest::act(int action, GameRng& rng) {
  State& s = state;
  if (s.terminal) return 0;
  double reward = 0;
  if (s.enemy_spawn_timer == 0) {
    spawn_enemy(rng);
    s.enemy_spawn_timer = s.enemy_spawn_speed;
  }
  if (s.diver_spawn_timer == 0) {
    spawn_diver(rng);
    s.diver_spawn_timer = kDiverSpawnSpeed;
  }

  if (action == kFire) {
    if (s.shot_timer == 0) {
      s.friendly_bullets.push_back({s.sub_x, s.sub_y, s.facing_right});
      s.shot_timer = kShotCoolDown;
    }
  } else if (action == kLeft) {
    s.sub_x = std::max(0, s.sub_x - 1);
    s.facing_right = false;
  } else if (action == kRight) {
    s.sub_x = std::min(kGrid - 1, s.sub_x + 1);
    s.facing_right = true;
  } else if (action == kUp) {
    s.sub_y = std::max(0, s.sub_y - 1);
  } else if (action == kDown) {
    s.sub_y = std::min(8, s.sub_y + 1);
  }

  for (int i = static_cast<int>(s.friendly_bullets.size()) - 1; i >= 0; --i) {
    Bullet& b = s.friendly_bullets[i];
    b.x += b.right ? 1 : -1;
    if (b.x < 0 || b.x > kGrid - 1) {
      s.friendly_bullets.erase(s.friendly_bullets.begin() + i);
      continue;
    }
    const auto at_bullet = [&](const Mover& m) { return m.x == b.x && m.y == b.y; };
    for (std::vector<Mover>* targets : {&s.fish, &s.subs}) {
      const auto hit = std::find_if(targets->begin(), targets->end(), at_bullet);
      if (hit != targets->end()) {
        targets->erase(hit);
        s.friendly_bullets.erase(s.friendly_bullets.begin() + i);
        reward += 1;
        break;
      }
    }
  }

  for (int i = static_cast<int>(s.divers.size()) - 1; i >= 0; --i) {
    Mover& d = s.divers[i];
    if (on_player(d.x, d.y) && s.diver_count < 6) {
      s.divers.erase(s.divers.begin() + i);
      ++s.diver_count;
    } else if (d.move_timer == 0) {
      d.move_timer = kDiverMoveInterval;
      d.x += d.right ? 1 : -1;
      if (d.x < 0 || d.x > kGrid - 1) {
        s.divers.erase(s.divers.begin() + i);
      } else if (on_player(d.x, d.y) && s.diver_count < 6) {
        s.divers.erase(s.divers.begin() + i);
        ++s.diver_count;
      }
    } else {
      --d.move_timer;
    }
  }

  reward += move_enemies(s.subs, true);

  for (int i = static_cast<int>(s.enemy_bullets.size()) - 1; i >= 0; --i) {
    Bullet& b = s.enemy_bullets[i];
    if (on_player(b.x, b.y)) s.terminal = true;
    b.x += b.right ? 1 : -1;
    if (b.x < 0 || b.x > kGrid - 1) {
      s.enemy_bullets.erase(s.enemy_bullets.begin() + i);
    } else if (on_player(b.x, b.y)) {
      s.terminal = true;
    }
  }

  reward += move_enemies(s.fish, false);

  if (s.enemy_spawn_timer > 0) --s.enemy_spawn_timer;
  if (s.diver_spawn_timer > 0) --s.diver_spawn_timer;
  if (s.shot_timer > 0) --s.shot_timer;
  if (s.oxygen <= 0) s.terminal = true;
  if (s.sub_y > 0) {
    --s.oxygen;
    s.surface = false;
  } else if (!s.surface) {
    if (s.diver_count == 0) {
      s.terminal = true;
    } else {
      reward += surface();
    }
  }
  return reward;
}

void Seaquest::observe(Planes planes) const {
  const State& s = state;
  planes.set(0, s.sub_y, s.sub_x);
  planes.set(1, s.sub_y, s.facing_right ? s.sub_x - 1 : s.sub_x + 1);
  const int oxygen_cells = std::max(0, s.oxygen) * 10 / kMaxOxygen;
  for (int x = 0; x < oxygen_cells; ++x) planes.set(7, kGrid - 1, x);
  for (int x = kGrid - 1 - s.diver_count; x < kGrid - 1; ++x) {
    if (x >= 0) planes.set(8, kGrid - 1, x);
  }
  for (const Bullet& b : s.friendly_bullets) planes.set(2, b.y, b.x);
  for (const Bullet& b : s.enemy_bullets) planes.set(4, b.y, b.x);
  const auto movers = [&](const std::vector<Mover>& list, int channel) {
    for (const Mover& m : list) {
      planes.set(channel, m.y, m.x);
      const int back = m.right ? m.x - 1 : m.x + 1;
      if (back >= 0 && back <= kGrid - 1) planes.set(3, m.y, back);
    }
  };
  movers(s.fish, 5);
  movers(s.subs, 6);
  movers(s.divers, 9);
}

}  // namespace sa_rl::envs::minatar
