// Breakout (spec section 2): a paddle, one ball, three rows of bricks that refill when cleared.

#include <algorithm>

#include "sa_rl/envs/minatar.h"

namespace sa_rl::envs::minatar {
namespace {

// Ball directions 0..3: up-left, up-right, down-right, down-left.
constexpr int kDx[4] = {-1, 1, 1, -1};
constexpr int kDy[4] = {-1, -1, 1, 1};
constexpr int kFlipX[4] = {1, 0, 3, 2};
constexpr int kFlipY[4] = {3, 2, 1, 0};
constexpr int kReverse[4] = {2, 3, 0, 1};

void fill_bricks(Breakout::State& s) {
  for (int y = 1; y <= 3; ++y) std::fill(s.bricks[y], s.bricks[y] + kGrid, true);
}

bool any_brick(const Breakout::State& s) {
  for (const auto& row : s.bricks) {
    if (std::any_of(row, row + kGrid, [](bool b) { return b; })) return true;
  }
  return false;
}

}  // namespace

const std::string& Breakout::name() const {
  static const std::string n = "Breakout";
  return n;
}

const std::vector<std::string>& Breakout::channel_names() const {
  static const std::vector<std::string> c = {"paddle", "ball", "trail", "brick"};
  return c;
}

const std::vector<int>& Breakout::minimal_actions() const {
  static const std::vector<int> a = {kNoop, kLeft, kRight};
  return a;
}

void Breakout::reset(GameRng& rng) {
  state = State();
  const bool from_right = rng.randint(0, 2) == 1;
  state.ball_x = from_right ? 9 : 0;
  state.ball_dir = from_right ? 3 : 2;
  state.last_x = state.ball_x;
  state.last_y = state.ball_y;
  fill_bricks(state);
}

double Breakout::act(int action, GameRng&) {
  State& s = state;
  if (s.terminal) return 0;
  double reward = 0;
  if (action == kLeft) s.pos = std::max(0, s.pos - 1);
  if (action == kRight) s.pos = std::min(kGrid - 1, s.pos + 1);

  s.last_x = s.ball_x;
  s.last_y = s.ball_y;
  int nx = s.ball_x + kDx[s.ball_dir], ny = s.ball_y + kDy[s.ball_dir];
  if (nx < 0 || nx > kGrid - 1) {
    nx = std::clamp(nx, 0, kGrid - 1);
    s.ball_dir = kFlipX[s.ball_dir];
  }
  bool brick_contact = false;
  if (ny < 0) {
    ny = 0;
    s.ball_dir = kFlipY[s.ball_dir];
  } else if (s.bricks[ny][nx]) {
    brick_contact = true;
    // Two brick contacts in a row: the second passes into the brick's cell.
    if (!s.strike) {
      reward += 1;
      s.strike = true;
      s.bricks[ny][nx] = false;
      ny = s.last_y;
      s.ball_dir = kFlipY[s.ball_dir];
    }
  } else if (ny == kGrid - 1) {
    if (!any_brick(s)) fill_bricks(s);
    if (s.ball_x == s.pos) {
      s.ball_dir = kFlipY[s.ball_dir];
      ny = s.last_y;
    } else if (nx == s.pos) {
      s.ball_dir = kReverse[s.ball_dir];
      ny = s.last_y;
    } else {
      s.terminal = true;
    }
  }
  if (!brick_contact) s.strike = false;
  s.ball_x = nx;
  s.ball_y = ny;
  return reward;
}

void Breakout::observe(Planes planes) const {
  const State& s = state;
  planes.set(0, kGrid - 1, s.pos);
  planes.set(1, s.ball_y, s.ball_x);
  planes.set(2, s.last_y, s.last_x);
  for (int y = 0; y < kGrid; ++y) {
    for (int x = 0; x < kGrid; ++x) {
      if (s.bricks[y][x]) planes.set(3, y, x);
    }
  }
}

}  // namespace sa_rl::envs::minatar
