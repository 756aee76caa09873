// Space Invaders (spec section 6): a block of 24 aliens that marches, drops and shoots; a new
// block (faster with ramping) replaces a cleared one. Fully deterministic.

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "sa_rl/envs/minatar.h"

namespace sa_rl::envs::minatar {
namespace {

using Map = bool[kGrid][kGrid];

void fill_aliens(Map& aliens) {
  for (int y = 0; y <= 3; ++y) {
    for (int x = 2; x <= 7; ++x) aliens[y][x] = true;
  }
}

bool column_has(const Map& m, int x) {
  for (int y = 0; y < kGrid; ++y) {
    if (m[y][x]) return true;
  }
  return false;
}

bool row_has(const Map& m, int y) {
  return std::any_of(m[y], m[y] + kGrid, [](bool b) { return b; });
}

// np.roll along rows (shift > 0 moves content down) or columns (shift > 0 moves it right).
void roll(Map& m, int shift, bool along_rows) {
  Map out;
  for (int y = 0; y < kGrid; ++y) {
    for (int x = 0; x < kGrid; ++x) {
      const int ty = along_rows ? (y + shift + kGrid) % kGrid : y;
      const int tx = along_rows ? x : (x + shift + kGrid) % kGrid;
      out[ty][tx] = m[y][x];
    }
  }
  std::memcpy(m, out, sizeof(Map));
}

}  // namespace

const std::string& SpaceInvaders::name() const {
  static const std::string n = "SpaceInvaders";
  return n;
}

const std::vector<std::string>& SpaceInvaders::channel_names() const {
  static const std::vector<std::string> c = {"cannon",      "alien",           "alien_left",
                                             "alien_right", "friendly_bullet", "enemy_bullet"};
  return c;
}

const std::vector<int>& SpaceInvaders::minimal_actions() const {
  static const std::vector<int> a = {kNoop, kLeft, kRight, kFire};
  return a;
}

void SpaceInvaders::reset(GameRng&) {
  state = State();
  fill_aliens(state.aliens);
}

int SpaceInvaders::alien_count() const {
  int n = 0;
  for (const auto& row : state.aliens) n += static_cast<int>(std::count(row, row + kGrid, true));
  return n;
}

double SpaceInvaders::act(int action, GameRng&) {
  State& s = state;
  if (s.terminal) return 0;
  double reward = 0;
  if (action == kFire) {
    if (s.shot_timer == 0) {
      s.friendly[kGrid - 1][s.pos] = true;
      s.shot_timer = kShotCoolDown;
    }
  } else if (action == kLeft) {
    s.pos = std::max(0, s.pos - 1);
  } else if (action == kRight) {
    s.pos = std::min(kGrid - 1, s.pos + 1);
  }

  roll(s.friendly, -1, true);
  std::fill(s.friendly[kGrid - 1], s.friendly[kGrid - 1] + kGrid, false);
  roll(s.enemy, 1, true);
  std::fill(s.enemy[0], s.enemy[0] + kGrid, false);
  if (s.enemy[kGrid - 1][s.pos]) s.terminal = true;

  if (s.aliens[kGrid - 1][s.pos]) s.terminal = true;
  if (s.alien_move_timer == 0) {
    s.alien_move_timer = std::min(alien_count(), s.move_interval);
    if ((column_has(s.aliens, 0) && s.alien_dir < 0) ||
        (column_has(s.aliens, kGrid - 1) && s.alien_dir > 0)) {
      s.alien_dir = -s.alien_dir;
      if (row_has(s.aliens, kGrid - 1)) s.terminal = true;
      roll(s.aliens, 1, true);
    } else {
      roll(s.aliens, s.alien_dir, false);
    }
    if (s.aliens[kGrid - 1][s.pos]) s.terminal = true;
  }

  if (s.alien_shot_timer == 0) {
    s.alien_shot_timer = kEnemyShotInterval;
    // Columns by distance from the cannon, the lower column first on ties.
    for (int d = 0; d < kGrid; ++d) {
      int hit_col = -1;
      for (const int x : {s.pos - d, s.pos + d}) {
        if (x >= 0 && x < kGrid && column_has(s.aliens, x)) {
          hit_col = x;
          break;
        }
      }
      if (hit_col < 0) continue;
      for (int y = kGrid - 1; y >= 0; --y) {
        if (s.aliens[y][hit_col]) {
          s.enemy[y][hit_col] = true;
          break;
        }
      }
      break;
    }
  }

  for (int y = 0; y < kGrid; ++y) {
    for (int x = 0; x < kGrid; ++x) {
      if (s.aliens[y][x] && s.friendly[y][x]) {
        reward += 1;
        s.aliens[y][x] = s.friendly[y][x] = false;
      }
    }
  }

  if (s.shot_timer > 0) --s.shot_timer;
  --s.alien_move_timer;
  --s.alien_shot_timer;
  if (alien_count() == 0) {
    if (s.move_interval > 6 && ramping_) {
      --s.move_interval;
      ++s.ramp_index;
    }
    fill_aliens(s.aliens);
  }
  return reward;
}

void SpaceInvaders::observe(Planes planes) const {
  const State& s = state;
  planes.set(0, kGrid - 1, s.pos);
  for (int y = 0; y < kGrid; ++y) {
    for (int x = 0; x < kGrid; ++x) {
      if (s.aliens[y][x]) {
        planes.set(1, y, x);
        planes.set(s.alien_dir < 0 ? 2 : 3, y, x);
      }
      if (s.friendly[y][x]) planes.set(4, y, x);
      if (s.enemy[y][x]) planes.set(5, y, x);
    }
  }
}

}  // namespace sa_rl::envs::minatar
