// Freeway (spec section 3): a chicken crossing eight lanes of cars; 2500-step time limit.

#include <algorithm>
#include <cstdlib>

#include "sa_rl/envs/minatar.h"

namespace sa_rl::envs::minatar {

const std::string& Freeway::name() const {
  static const std::string n = "Freeway";
  return n;
}

const std::vector<std::string>& Freeway::channel_names() const {
  static const std::vector<std::string> c = {"chicken", "car",    "speed1", "speed2",
                                             "speed3",  "speed4", "speed5"};
  return c;
}

const std::vector<int>& Freeway::minimal_actions() const {
  static const std::vector<int> a = {kNoop, kUp, kDown};
  return a;
}

// All eight speeds are drawn before the eight directions, as the reference's vector draws.
void Freeway::randomize_cars(GameRng& rng, bool place) {
  int speeds[8];
  for (int& s : speeds) s = rng.randint(1, 6);
  for (int& s : speeds) {
    if (rng.rand() < 0.5) s = -s;
  }
  for (int i = 0; i < 8; ++i) {
    Car& car = state.cars[i];
    if (place) {
      car.x = 0;
      car.y = i + 1;
    }
    car.timer = std::abs(speeds[i]);
    car.speed = speeds[i];
  }
}

void Freeway::reset(GameRng& rng) {
  state = State();
  randomize_cars(rng, true);
}

double Freeway::act(int action, GameRng& rng) {
  State& s = state;
  if (s.terminal) return 0;
  double reward = 0;
  if (action == kUp && s.move_timer == 0) {
    s.move_timer = kPlayerSpeed;
    s.pos = std::max(0, s.pos - 1);
  } else if (action == kDown && s.move_timer == 0) {
    s.move_timer = kPlayerSpeed;
    s.pos = std::min(kGrid - 1, s.pos + 1);
  }
  if (s.pos == 0) {
    reward += 1;
    randomize_cars(rng, false);
    s.pos = kGrid - 1;
  }
  for (Car& car : s.cars) {
    if (car.x == 4 && car.y == s.pos) s.pos = kGrid - 1;
    if (car.timer == 0) {
      car.timer = std::abs(car.speed);
      car.x += car.speed > 0 ? 1 : -1;
      if (car.x < 0) car.x = kGrid - 1;
      if (car.x > kGrid - 1) car.x = 0;
      if (car.x == 4 && car.y == s.pos) s.pos = kGrid - 1;
    } else {
      --car.timer;
    }
  }
  if (s.move_timer > 0) --s.move_timer;
  if (--s.terminate_timer < 0) s.terminal = true;
  return reward;
}

void Freeway::observe(Planes planes) const {
  const State& s = state;
  planes.set(0, s.pos, 4);
  for (const Car& car : s.cars) {
    planes.set(1, car.y, car.x);
    int back = car.speed > 0 ? car.x - 1 : car.x + 1;
    if (back < 0) back = kGrid - 1;
    if (back > kGrid - 1) back = 0;
    planes.set(1 + std::abs(car.speed), car.y, back);
  }
}

}  // namespace sa_rl::envs::minatar
