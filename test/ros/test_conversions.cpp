#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "input_error.h"
#include "sa_rl/common/error.h"
#include "sa_rl/ros/conversions.h"

namespace sa_rl::ros_bridge {
namespace {

PolicySnapshot snapshot() {
  Rng rng(1);
  PolicySnapshot s;
  s.version = 7;
  s.algorithm = "ppo";
  s.policy.network =
      nn::Network::mlp(11, {64, 64}, 3, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.policy.network.initialize_orthogonal(rng, std::sqrt(2.0), 0.01);
  s.policy.log_std = {-0.5f, -0.4f, -0.3f};
  nn::ObservationFilter f(11, 10.0);
  nn::Matrix obs = nn::Matrix::Random(50, 11);
  f.apply(obs);
  s.policy.observation_filter = f;
  s.value = nn::Network::mlp(11, {64, 64}, 1, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.value->initialize_uniform(rng);
  return s;
}

std::string error_of(const PolicyParams& msg) {
  return test::input_error_of([&] { snapshot_from_msg(msg); });
}

TEST(Conversions, PolicyParamsRoundTripIsExact) {
  const PolicySnapshot s = snapshot();
  const PolicySnapshot back = snapshot_from_msg(to_msg(s));
  EXPECT_EQ(back.version, 7u);
  EXPECT_EQ(back.algorithm, "ppo");
  EXPECT_EQ(back.policy.network.parameters(), s.policy.network.parameters());
  EXPECT_TRUE(back.policy.network.layout() == s.policy.network.layout());
  EXPECT_EQ(back.policy.log_std, s.policy.log_std);
  ASSERT_TRUE(back.value.has_value());
  EXPECT_EQ(back.value->parameters(), s.value->parameters());
  ASSERT_TRUE(back.policy.observation_filter.has_value());
  EXPECT_EQ(back.policy.observation_filter->stats().mean(),
            s.policy.observation_filter->stats().mean());
  EXPECT_EQ(back.policy.observation_filter->stats().count(), 50u);
  const nn::Matrix x = nn::Matrix::Random(4, 11);
  EXPECT_EQ(back.policy.network.predict(x), s.policy.network.predict(x));
}

// ATLA's and PA-ATLA's adversaries travel with their kind: SA-RL's maps the agent's 11
// observations to 11 values, PA-AD's director to one per action (3); a director whose outputs do
// not fit its kind, an unknown kind, and a message of before the field (sa_rl) are handled.
TEST(Conversions, AtlaAdversariesTravelWithTheirKind) {
  Rng rng(3);
  for (const auto kind : {algorithms::AdversaryKind::kState, algorithms::AdversaryKind::kPolicy}) {
    PolicySnapshot s = snapshot();
    const int outputs = kind == algorithms::AdversaryKind::kState ? 11 : 3;
    s.atla_role = "agent";
    s.atla_eps = 0.075;
    s.atla_adversary_kind = kind;
    nn::NetworkFile adversary;
    adversary.network = nn::Network::mlp(11, {16}, outputs, nn::Activation::kTanh,
                                         nn::Activation::kIdentity);
    adversary.network.initialize_uniform(rng);
    adversary.log_std.assign(static_cast<size_t>(outputs), 0.0f);
    adversary.observation_filter = nn::ObservationFilter(11, 10.0);
    s.atla_adversary = adversary;
    s.atla_adversary_value = *s.value;
    PolicyParams msg = to_msg(s);
    EXPECT_EQ(msg.atla_adversary_kind, algorithms::adversary_kind_name(kind));
    const PolicySnapshot back = snapshot_from_msg(msg);
    EXPECT_EQ(back.atla_adversary_kind, kind);
    EXPECT_EQ(back.atla_adversary->network.parameters(), adversary.network.parameters());
    // The other kind's shape is refused, naming the kind.
    msg.atla_adversary_kind = kind == algorithms::AdversaryKind::kState ? "paad" : "sa_rl";
    EXPECT_NE(error_of(msg).find("atla_adversary: expected a network"), std::string::npos);
    msg.atla_adversary_kind = "bogus";
    EXPECT_NE(error_of(msg).find("atla_adversary_kind"), std::string::npos);
    msg.atla_adversary_kind = "";  // an older message: SA-RL's
    if (kind == algorithms::AdversaryKind::kState) {
      EXPECT_EQ(snapshot_from_msg(msg).atla_adversary_kind, kind);
    } else {
      EXPECT_NE(error_of(msg).find("atla_adversary"), std::string::npos);
    }
  }
}

TEST(Conversions, ConvNetworksTravelToo) {
  nn::Network net(4, 10, 10);
  net.conv2d(8, 3, 1, 0, nn::Activation::kRelu).flatten().dense(6, nn::Activation::kIdentity);
  Rng rng(2);
  net.initialize_uniform(rng);
  EXPECT_EQ(network_from_msg(to_msg(net)).parameters(), net.parameters());
}

TEST(Conversions, MalformedPolicyParamsAreRefusedWithTheReason) {
  PolicyParams m = to_msg(snapshot());
  m.policy.parameters.pop_back();
  EXPECT_NE(error_of(m).find("policy.parameters: "), std::string::npos) << error_of(m);
  m = to_msg(snapshot());
  m.policy.parameters[5] = std::nanf("");
  EXPECT_NE(error_of(m).find("not finite"), std::string::npos) << error_of(m);
  m = to_msg(snapshot());
  m.policy.architecture = "{oops";
  EXPECT_EQ(error_of(m), "policy.architecture: not valid JSON");
  m = to_msg(snapshot());
  m.log_std.push_back(0.0f);
  EXPECT_EQ(error_of(m), "log_std: 4 values, expected 3");
  m = to_msg(snapshot());
  m.observation_filter.mean.pop_back();
  EXPECT_EQ(error_of(m), "observation_filter: 10 means and 11 m2 values, expected 11");
  m = to_msg(snapshot());
  m.value = to_msg(nn::Network::mlp(5, {4}, 1, nn::Activation::kTanh, nn::Activation::kIdentity));
  EXPECT_EQ(error_of(m), "value: input size is neither the policy's (V) nor state + action (Q)");
  m = to_msg(snapshot());
  m.eps_scale = {1.0f, 2.0f};
  EXPECT_EQ(error_of(m), "eps_scale: 2 values, expected 11");
  m.eps_scale.assign(11, 1.0f);
  m.eps_scale[3] = -1.0f;
  EXPECT_EQ(error_of(m), "eps_scale: expected finite values >= 0");
  m = to_msg(snapshot());
  m.action_scale = {1.0f, 0.0f, 1.0f};
  EXPECT_EQ(error_of(m), "action_scale: expected finite values > 0");
  // A deterministic policy's exploration noise is checked too.
  m = to_msg(snapshot());
  m.log_std.clear();
  EXPECT_EQ(error_of(m), "log_std: a gaussian policy needs one per action");
  m.policy_kind = "deterministic";
  m.ou_dt = 0;
  EXPECT_NE(error_of(m).find("ou_*: ou_dt"), std::string::npos) << error_of(m);
  m = to_msg(snapshot());
  m.policy_kind = "sparse";
  EXPECT_NE(error_of(m).find("policy_kind: unknown policy kind 'sparse'"), std::string::npos);
  m = to_msg(snapshot());
  m.policy.parameters.push_back(1.0f);
  EXPECT_NE(error_of(m).find("the architecture has"), std::string::npos) << error_of(m);
}

Rollout good_rollout() {
  Rollout r;
  r.steps = 4;
  r.envs = 2;
  r.observation_size = 3;
  r.action_size = 1;
  r.observations.assign(24, 0.5f);
  r.policy_observations.assign(24, 0.1f);
  r.actions.assign(8, 0.0f);
  r.rewards.assign(8, 1.0f);
  r.terminated.assign(8, 0);
  r.truncated.assign(8, 0);
  r.perturbed.assign(8, 1);
  r.log_probs.assign(8, -1.0f);
  r.values.assign(8, 0.0f);
  r.final_values.assign(8, 0.0f);
  r.last_values.assign(2, 0.0f);
  r.episode_returns = {3.0f};
  r.episode_lengths = {3};
  return r;
}

TEST(Conversions, RolloutValidation) {
  EXPECT_EQ(rollout_problem(good_rollout()), "");
  Rollout r = good_rollout();
  r.rewards.pop_back();
  EXPECT_EQ(rollout_problem(r), "rewards: 7 values, expected 8");
  r = good_rollout();
  r.policy_observations[3] = INFINITY;
  EXPECT_EQ(rollout_problem(r), "policy_observations: non-finite value");
  r = good_rollout();
  r.episode_lengths.clear();
  EXPECT_EQ(rollout_problem(r), "episode_lengths: 0 values, expected 1");
  r = good_rollout();
  r.steps = 0;
  EXPECT_NE(rollout_problem(r), "");
  r = good_rollout();
  r.perturbed.pop_back();
  EXPECT_EQ(rollout_problem(r), "perturbed: 7 values, expected 8");
}

TEST(Conversions, RolloutSizesWhoseProductWrapsAreRefusedBeforeAnyProduct) {
  // 2^31 x 2^31 x 3 wraps a 64-bit product around to a small number in naive code.
  Rollout r = good_rollout();
  r.steps = 0x80000000u;
  r.envs = 2;
  EXPECT_NE(rollout_problem(r).find("above their caps"), std::string::npos) << rollout_problem(r);
  r = good_rollout();
  r.steps = 1u << 16;
  r.envs = 1u << 12;
  r.observation_size = 1u << 16;
  EXPECT_NE(rollout_problem(r).find("above the cap"), std::string::npos) << rollout_problem(r);
  r = good_rollout();
  r.episode_returns.assign(9, 1.0f);
  r.episode_lengths.assign(9, 1);
  EXPECT_EQ(rollout_problem(r), "more finished episodes than steps");
}

TEST(Conversions, ChunkOriginAndPerturbedStepsTravel) {
  algorithms::StepChunk c = chunk_from_msg(good_rollout());
  c.perturbed = {1, 1, 0, 1, 1, 1, 1, 0};
  const Rollout m = to_msg(c, {3, 44, 5, 66, 7});
  EXPECT_EQ(m.actor_id, 3u);
  EXPECT_EQ(m.actor_epoch, 44u);
  EXPECT_EQ(m.sequence, 5u);
  EXPECT_EQ(m.learner_epoch, 66u);
  EXPECT_EQ(m.policy_version, 7u);
  EXPECT_EQ(chunk_from_msg(m).perturbed, c.perturbed);
}

// A recurrent policy travels as its recurrent architecture and parameters, with its recurrent
// value; a feed-forward network under the recurrent kind, a missing value, or ATLA with it are
// refused.
TEST(Conversions, RecurrentPoliciesTravelWithTheirValue) {
  Rng rng(4);
  PolicySnapshot s = snapshot();
  s.algorithm = "ppo_lstm";
  s.kind = algorithms::PolicyKind::kRecurrentGaussian;
  s.policy.network = nn::Network();
  s.policy.recurrent = nn::RecurrentNetwork(11, 8, 6, 3);
  s.policy.recurrent->initialize_reference(rng, 1.0, 1.0);
  s.value.reset();
  s.recurrent_value = nn::RecurrentNetwork(11, 8, 6, 1);
  s.recurrent_value->initialize_reference(rng, 1.0, 1.0);
  const PolicyParams msg = to_msg(s);
  EXPECT_EQ(msg.policy_kind, "recurrent_gaussian");
  const PolicySnapshot back = snapshot_from_msg(msg);
  ASSERT_TRUE(back.policy.recurrent.has_value());
  ASSERT_TRUE(back.recurrent_value.has_value());
  EXPECT_FALSE(back.value.has_value());
  EXPECT_TRUE(algorithms::is_recurrent(back));
  EXPECT_FALSE(algorithms::is_deterministic(back));
  EXPECT_EQ(nn::recurrent_parameters(*back.policy.recurrent),
            nn::recurrent_parameters(*s.policy.recurrent));
  EXPECT_EQ(nn::recurrent_parameters(*back.recurrent_value),
            nn::recurrent_parameters(*s.recurrent_value));
  EXPECT_EQ(back.policy.log_std, s.policy.log_std);

  PolicyParams no_value = msg;
  no_value.value = NetworkParams();
  EXPECT_NE(error_of(no_value).find("value."), std::string::npos);
  PolicyParams feed_forward = msg;
  feed_forward.policy = to_msg(snapshot().policy.network);
  EXPECT_NE(error_of(feed_forward).find("policy.architecture"), std::string::npos)
      << error_of(feed_forward);
  PolicyParams atla = msg;
  atla.atla_role = "agent";
  EXPECT_NE(error_of(atla).find("atla_eps"), std::string::npos) << error_of(atla);
  PolicyParams no_log_std = msg;
  no_log_std.log_std.clear();
  EXPECT_NE(error_of(no_log_std).find("needs one per action"), std::string::npos);
}

// The chunk's recorded LSTM states travel exactly (copies x hidden, row-major) and are checked.
TEST(Conversions, RecurrentStatesOfAChunkTravelAndAreChecked) {
  algorithms::StepChunk c = chunk_from_msg(good_rollout());
  EXPECT_EQ(to_msg(c, {}).recurrent_hidden, 0u);
  const Eigen::Index envs = c.envs;
  c.policy_h = nn::Matrix::Random(envs, 3);
  c.policy_c = nn::Matrix::Random(envs, 3);
  c.value_h = nn::Matrix::Random(envs, 3);
  c.value_c = nn::Matrix::Random(envs, 3);
  Rollout m = to_msg(c, {});
  EXPECT_EQ(m.recurrent_hidden, 3u);
  EXPECT_EQ(rollout_problem(m), "");
  const algorithms::StepChunk back = chunk_from_msg(m);
  EXPECT_EQ(back.policy_h, c.policy_h);
  EXPECT_EQ(back.policy_c, c.policy_c);
  EXPECT_EQ(back.value_h, c.value_h);
  EXPECT_EQ(back.value_c, c.value_c);
  EXPECT_EQ(m.policy_h[3], c.policy_h(1, 0)) << "row-major, copy by copy";
  m.value_c.pop_back();
  EXPECT_EQ(rollout_problem(m), "value_c: " + std::to_string(envs * 3 - 1) + " values, expected " +
                                    std::to_string(envs * 3));
  m = to_msg(c, {});
  m.policy_h[0] = NAN;
  EXPECT_EQ(rollout_problem(m), "policy_h: non-finite value");
  m = to_msg(c, {});
  m.recurrent_hidden = 1u << 30;
  EXPECT_NE(rollout_problem(m).find("recurrent_hidden above its cap"), std::string::npos);
}

TEST(Conversions, SimulatorStatesTravelExactlyAndAreChecked) {
  algorithms::StepChunk c = chunk_from_msg(good_rollout());
  EXPECT_EQ(c.simulator_states.size(), 0);
  EXPECT_EQ(to_msg(c, {}).simulator_state_size, 0u);
  c.simulator_states.resize(8, 5);
  for (Eigen::Index i = 0; i < c.simulator_states.size(); ++i)
    c.simulator_states.data()[i] = 1.0 / 3.0 + static_cast<double>(i);  // not a float value
  Rollout m = to_msg(c, {});
  EXPECT_EQ(m.simulator_state_size, 5u);
  EXPECT_EQ(rollout_problem(m), "");
  EXPECT_EQ(chunk_from_msg(m).simulator_states, c.simulator_states);
  EXPECT_EQ(m.simulator_states[5], c.simulator_states(1, 0)) << "row-major like the rest";
  m.simulator_states.pop_back();
  EXPECT_EQ(rollout_problem(m), "simulator_states: 39 values, expected 40");
  m = to_msg(c, {});
  m.simulator_states[7] = NAN;
  EXPECT_EQ(rollout_problem(m), "simulator_states: non-finite value");
  m = to_msg(c, {});
  m.simulator_state_size = 1u << 30;
  EXPECT_NE(rollout_problem(m).find("simulator_state_size above its cap"), std::string::npos);
}

TEST(Conversions, TrainStatsRowsMatchTheHeaderAndLeaveNanEmpty) {
  TrainStats st;
  st.iteration = 7;
  st.policy_version = 7;
  st.env_steps = 14336;
  st.mean_return = std::nan("");
  st.policy_loss = -0.25;
  st.sa_eps = 0.075;
  // Through the core's report, as the learner records it.
  const std::string header = algorithms::train_stats_csv_header(),
                    row = algorithms::train_stats_csv_row(report_from_msg(st), 12.5);
  auto cells = [](const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    for (char c : line.substr(0, line.size() - 1)) {
      if (c == ',') {
        out.push_back(cell);
        cell.clear();
      } else {
        cell += c;
      }
    }
    out.push_back(cell);
    return out;
  };
  ASSERT_EQ(header.back(), '\n');
  ASSERT_EQ(row.back(), '\n');
  const auto names = cells(header), values = cells(row);
  ASSERT_EQ(names.size(), values.size());
  std::map<std::string, std::string> by;
  for (size_t k = 0; k < names.size(); ++k) by[names[k]] = values[k];
  EXPECT_EQ(by["iteration"], "7");
  EXPECT_EQ(by["env_steps"], "14336");
  EXPECT_EQ(by["seconds"], "12.5");
  EXPECT_EQ(by["mean_return"], "") << "NaN: no episode ended";
  EXPECT_EQ(by["policy_loss"], "-0.25");
  EXPECT_EQ(by["sa_eps"], "0.075");
}

TEST(Conversions, GrantsTravelAndMismatchedArraysAreRefused) {
  PolicyParams m = to_msg(snapshot());
  set_grants(m, {{1, {0, 9}, 512}, {2, {1, 8}, 256}});
  const std::vector<algorithms::Grant> g = grants_from_msg(m);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[1].id, 2u);
  EXPECT_EQ(g[1].stream, (algorithms::StreamId{1, 8}));
  EXPECT_EQ(g[1].steps, 256);
  m.share_steps.pop_back();
  EXPECT_NE(test::input_error_of([&] { grants_from_msg(m); }).find("expected equal"),
            std::string::npos);
}

TEST(Conversions, RequestChecksNameWhatIsWrong) {
  Perturb::Request p;
  p.attack = "random";
  p.eps = 0.1;
  p.batch = 2;
  p.observation_size = 3;
  p.observations.assign(6, 0.0f);
  EXPECT_FALSE(perturb_request_problem(p, 3).has_value());
  EXPECT_EQ(perturb_request_problem(p, 4)->kind, "request.dimension");
  p.batch = 0x80000000u;  // x 3 does not fit 32 bits
  EXPECT_EQ(perturb_request_problem(p, 3)->kind, "request.size");
  p.batch = 2;
  p.attack = "nope";
  EXPECT_EQ(perturb_request_problem(p, 3)->kind, "request.attack");
  // A recurrent victim's states: batch x victim_hidden each, finite.
  p.attack = "mad";
  p.victim_hidden = 4;
  for (auto* v : {&p.victim_policy_h, &p.victim_policy_c, &p.victim_value_h, &p.victim_value_c})
    v->assign(8, 0.5f);
  EXPECT_FALSE(perturb_request_problem(p, 3).has_value());
  p.victim_value_c.pop_back();
  EXPECT_EQ(perturb_request_problem(p, 3)->reason, "victim_value_c: 7 values, expected 8");
  p.victim_value_c.push_back(NAN);
  EXPECT_EQ(perturb_request_problem(p, 3)->reason, "victim_value_c: non-finite value");
  EXPECT_EQ(perturb_request_problem(p, 3)->kind, "request.victim_state");
  p.victim_value_c.back() = 0.0f;
  p.victim_hidden = 1u << 30;
  EXPECT_EQ(perturb_request_problem(p, 3)->kind, "request.victim_state");
  Certify::Request c;
  c.batch = 1;
  c.observation_size = 2;
  c.observations = {0.0f, NAN};
  EXPECT_EQ(certify_request_problem(c, 2)->kind, "request.values");
  c.observations = {0.0f, 1.0f};
  c.method = "crown";
  EXPECT_FALSE(certify_request_problem(c, 2).has_value());
  c.kind = "other";
  EXPECT_EQ(certify_request_problem(c, 2)->kind, "request.kind");
}

}  // namespace
}  // namespace sa_rl::ros_bridge
