// certify_tool: bounds and certificates of a network (our JSON format) on a CSV of states.

#include <algorithm>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "sa_rl/bounds/certificates.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/cli.h"
#include "sa_rl/common/csv.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/stats.h"
#include "sa_rl/nn/network_json.h"

using namespace sa_rl;
using nlohmann::ordered_json;

namespace {

double mean_of(const Eigen::VectorXd& v) { return v.size() ? v.mean() : 0.0; }
double median_of(const Eigen::VectorXd& v) {
  return v.size() ? median(std::vector<double>(v.data(), v.data() + v.size())) : 0.0;
}

int run(int argc, char** argv) {
  CommandLine cli(
      "certify_tool",
      "Bounds a network's outputs over the l-inf ball of radius eps around each state and\n"
      "computes the paper's certificates. With an observation filter in the network file, states\n"
      "are normalized first and eps is in normalized units (eps * std per raw dimension), the\n"
      "box clipped to the filter's range. With an eps_scale (DDPG: the state std), the ball's\n"
      "radius in dimension i is eps * eps_scale[i].",
      {{"network", "NET.json", "the network (sa_rl JSON format; required)"},
       {"states", "S.csv", "one state per row (required)"},
       {"eps", "EPS", "radius of the l-inf ball (required)"},
       {"method", "ibp|crown-ibp|crown|alpha-crown", "bound propagation method (default crown)"},
       {"alpha-iterations", "N",
        "alpha-crown: Adam steps on the relaxation (default 20; 0 gives crown)"},
       {"certificate", "bounds|kl|action|dqn",
        "bounds: output bounds; kl: Gaussian policy KL bound; action: deterministic policy action "
        "change; dqn: action certification (default bounds)"},
       {"json", "", "print one JSON object"},
       {"output", "FILE", "also write the JSON to FILE (atomically)"}});
  if (!cli.parse(argc, argv)) return 0;
  const std::string network_path = cli.required("network");
  const std::string states_path = cli.required("states");
  if (!cli.value("eps")) throw InputError("missing option --eps EPS");
  const double eps = cli.number("eps", 0);
  if (!(eps >= 0)) throw InputError("option --eps: expected a number >= 0");
  const bounds::Method method = bounds::method_from_string(cli.value("method").value_or("crown"));
  bounds::AlphaCrownOptions alpha;
  if (cli.value("alpha-iterations")) {
    const double n = cli.number("alpha-iterations", 20);
    if (!(n >= 0 && n <= 100000 && n == static_cast<int>(n)))
      throw InputError("option --alpha-iterations: expected an integer >= 0");
    alpha.iterations = static_cast<int>(n);
  }
  const std::string certificate = cli.value("certificate").value_or("bounds");
  if (certificate != "bounds" && certificate != "kl" && certificate != "action" &&
      certificate != "dqn") {
    throw InputError("option --certificate: expected bounds, kl, action or dqn, got '" +
                     certificate + "'");
  }

  const nn::NetworkFile file = nn::load_network_file(network_path);
  if (file.recurrent)
    throw InputError(network_path +
                     ": a recurrent network: no certificate is computed for it (a sound bound of "
                     "an LSTM step over its state is not implemented)");
  const nn::Network& net = file.network;
  if (certificate == "kl" && static_cast<int>(file.log_std.size()) != net.output_size()) {
    throw InputError(network_path + ": --certificate kl needs a Gaussian policy: a log_std with " +
                     std::to_string(net.output_size()) + " entries");
  }
  if (certificate == "dqn" && net.output_size() < 2) {
    throw InputError(network_path +
                     ": --certificate dqn needs a Q network with at least 2 outputs");
  }
  const nn::Matrix raw = read_csv_matrix(states_path, net.input_size());
  nn::Matrix x = raw;
  std::optional<std::pair<float, float>> clip;
  if (file.observation_filter) {
    x = file.observation_filter->normalize(raw);
    const float c = static_cast<float>(file.observation_filter->clip());
    clip = std::make_pair(-c, c);
  }
  // DDPG's policy files scale the ball per dimension (eps_scale: the state std).
  const bounds::InputBox<float> box = bounds::scaled_box(x, eps, file.eps_scale, clip);

  ordered_json out;
  out["network"] = network_path;
  out["states"] = states_path;
  out["num_states"] = x.rows();
  out["eps"] = eps;
  out["normalized"] = file.observation_filter.has_value();
  out["eps_scaled"] = !file.eps_scale.empty();
  out["method"] = bounds::to_string(method);
  if (method == bounds::Method::kAlphaCrown) out["alpha_iterations"] = alpha.iterations;
  out["certificate"] = certificate;
  ordered_json per_state = ordered_json::array();
  ordered_json summary;
  std::ostringstream text;
  text << std::setprecision(6);

  nn::Tape<float> tape(false);
  if (certificate == "dqn") {
    const bounds::ActionCertification c =
        bounds::certify_greedy_actions(net, x, box, method, alpha);
    int certified = 0;
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      per_state.push_back({{"greedy", c.greedy[i]},
                           {"certified", c.certified[i] != 0},
                           {"worst_margin", c.worst_margin(i)}});
      certified += c.certified[i];
    }
    summary = {{"certification_rate", c.rate}, {"certified", certified}};
    text << "action certification rate: " << c.rate << " (" << certified << " of " << x.rows()
         << " states)\n";
  } else {
    const bounds::OutputBounds<float> b =
        bounds::compute_bounds(tape, net, box, method, nullptr, nullptr, alpha);
    const nn::Matrix lower = b.lower.value(), upper = b.upper.value();
    if (certificate == "bounds") {
      const Eigen::VectorXd width = (upper - lower).cast<double>().rowwise().mean();
      for (Eigen::Index i = 0; i < x.rows(); ++i) {
        per_state.push_back(
            {{"lower", std::vector<float>(lower.row(i).data(), lower.row(i).data() + lower.cols())},
             {"upper",
              std::vector<float>(upper.row(i).data(), upper.row(i).data() + upper.cols())}});
      }
      summary = {{"mean_width", mean_of(width)}, {"max_width", width.maxCoeff()}};
      text << "mean output bound width: " << mean_of(width) << ", max " << width.maxCoeff() << "\n";
    } else if (certificate == "kl") {
      nn::Matrix log_std(1, net.output_size());
      std::copy(file.log_std.begin(), file.log_std.end(), log_std.data());
      const Eigen::VectorXd kl =
          bounds::gaussian_kl_upper_bound(b, tape.constant(net.predict(x)), tape.constant(log_std))
              .value()
              .col(0)
              .cast<double>();
      for (Eigen::Index i = 0; i < x.rows(); ++i) per_state.push_back({{"kl_upper_bound", kl(i)}});
      summary = {{"mean", mean_of(kl)}, {"median", median_of(kl)}, {"max", kl.maxCoeff()}};
      text << "KL upper bound: mean " << mean_of(kl) << ", median " << median_of(kl) << ", max "
           << kl.maxCoeff() << "\n";
    } else {
      const bounds::ActionChangeBounds c =
          bounds::certify_action_change(net, x, box, method, alpha);
      for (Eigen::Index i = 0; i < x.rows(); ++i) {
        per_state.push_back(
            {{"l1", c.l1(i)}, {"l2", c.l2(i)}, {"linf", c.linf(i)}, {"range", c.range(i)}});
      }
      summary = {{"l1", mean_of(c.l1)},
                 {"l2", mean_of(c.l2)},
                 {"linf", mean_of(c.linf)},
                 {"range", mean_of(c.range)}};
      text << "action change upper bounds (means): l1 " << mean_of(c.l1) << ", l2 " << mean_of(c.l2)
           << ", linf " << mean_of(c.linf) << ", range " << mean_of(c.range) << "\n";
    }
  }
  out["summary"] = summary;
  out["per_state"] = per_state;
  if (auto path = cli.value("output")) write_file_atomically(*path, out.dump(1) + "\n");
  if (cli.flag("json")) {
    std::cout << out.dump() << "\n";
  } else {
    std::cout << "network " << network_path << ", " << x.rows() << " states, eps " << eps
              << (file.observation_filter ? " (normalized units)" : "") << ", method "
              << bounds::to_string(method) << "\n"
              << text.str();
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("certify_tool", [&] { return run(argc, argv); });
}
