#include "sa_rl/algorithms/training_report.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace sa_rl::algorithms {

std::string train_stats_csv_header() {
  return "iteration,policy_version,env_steps,seconds,steps_per_second,mean_return,episodes,"
         "policy_loss,value_loss,entropy,approx_kl,clip_fraction,update_seconds,sa_regularizer,"
         "sa_eps,sa_seconds,actors,regrants,updates,update_ratio,replay_size,q_mean,atla_role\n";
}

std::string train_stats_csv_row(const TrainingReport& s, double seconds) {
  std::ostringstream row;
  row.precision(9);
  // NaN (an iteration without a finished episode) is written empty.
  auto number = [&](double v) -> std::ostringstream& {
    if (std::isfinite(v)) row << v;
    return row;
  };
  row << s.iteration << ',' << s.policy_version << ',' << s.env_steps << ',';
  number(seconds) << ',';
  number(s.steps_per_second) << ',';
  number(s.mean_return) << ',' << s.episodes << ',';
  for (double v : {s.policy_loss, s.value_loss, s.entropy, s.approx_kl, s.clip_fraction,
                   s.update_seconds, s.sa_regularizer, s.sa_eps, s.sa_seconds})
    number(v) << ',';
  row << s.actors << ',' << s.regrants << ',' << s.updates << ',';
  number(s.update_ratio) << ',' << s.replay_size << ',';
  number(s.q_mean) << ',' << s.atla_role << '\n';
  return row.str();
}

void TrainingCurve::add(const TrainingReport& r, double seconds_this_process) {
  if (csv_.empty()) csv_ = train_stats_csv_header();
  csv_ += train_stats_csv_row(r, seconds_before_ + seconds_this_process);
}

void TrainingCurve::restore(const std::string& csv, uint64_t up_to) {
  csv_.clear();
  seconds_before_ = 0;
  std::istringstream in(csv);
  std::string line;
  if (!std::getline(in, line) || line + "\n" != train_stats_csv_header()) return;
  csv_ = line + "\n";
  while (std::getline(in, line)) {
    const size_t comma = line.find(',');
    if (comma == std::string::npos) continue;
    char* end = nullptr;
    const unsigned long long iteration = std::strtoull(line.c_str(), &end, 10);
    if (end != line.c_str() + comma) break;  // a malformed row: the curve is kept up to it
    if (iteration > up_to) break;
    csv_ += line + "\n";
    // The 4th column: seconds of training so far.
    size_t at = comma;
    for (int k = 0; k < 2 && at != std::string::npos; ++k) at = line.find(',', at + 1);
    if (at != std::string::npos) seconds_before_ = std::atof(line.c_str() + at + 1);
  }
}

}  // namespace sa_rl::algorithms
