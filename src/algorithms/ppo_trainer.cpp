#include "sa_rl/algorithms/ppo_trainer.h"

#include "sa_rl/algorithms/recurrent_ppo_trainer.h"

#include <set>
#include <sstream>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

nlohmann::json reward_scaler_json(const RewardScaler::State& r) {
  nlohmann::json returns = nlohmann::json::array();
  for (const auto& [key, g] : r.returns) returns.push_back({key.first, key.second, g});
  return {{"count", r.count}, {"mean", r.mean}, {"m2", r.m2}, {"returns", returns}};
}

RewardScaler::State reward_scaler_from_json(const nlohmann::json& j, const std::string& where) {
  try {
    RewardScaler::State rs;
    rs.count = j.at("count").get<uint64_t>();
    rs.mean = j.at("mean").get<double>();
    rs.m2 = j.at("m2").get<double>();
    for (const auto& r : j.at("returns"))
      rs.returns.push_back({{r.at(0).get<uint64_t>(), r.at(1).get<int>()}, r.at(2).get<double>()});
    return rs;
  } catch (const std::exception& e) {
    throw InputError(where + ": reward_scaler: " + e.what());
  }
}

const char* kOptimizerNames[3] = {"policy", "log_std", "value"};

std::string regularized_name(const PpoConfig& c) {
  return c.regularizer == Regularizer::kNone ? "ppo"
                                             : std::string("sa_ppo_") + regularizer_name(c.regularizer);
}

// The config's regularizer must be what the algorithm says: sa_* needs one, the others none.
void check_regularizer(const TrainerSetup& setup, const PpoConfig& c, bool regularized,
                       const std::string& algorithm, const std::string& key) {
  if (regularized == (c.regularizer != Regularizer::kNone)) return;
  throw InputError(setup.config_name() + ": " + key + ": algorithm " + algorithm +
                   (regularized ? " needs sgld or convex"
                                : " trains without one; use " +
                                      (algorithm == "ppo" ? std::string("sa_ppo")
                                                          : "atla_sa_ppo")));
}


}  // namespace

int checked_steps(const TrainerSetup& setup, int config_steps) {
  if (setup.steps_per_iteration < 0)
    throw InputError("~steps_per_iteration: expected an integer >= 0 (0: the config's)");
  return setup.steps_per_iteration > 0 ? static_cast<int>(setup.steps_per_iteration)
                                       : config_steps;
}

long checked_iterations(const TrainerSetup& setup) {
  if (setup.iterations < 1) throw InputError("~iterations: expected an integer >= 1");
  return setup.iterations;
}

// ---- PpoExperience, IterationTally --------------------------------------------------------

PpoExperience::PpoExperience(int observation_size, const PpoConfig& config)
    : filter_(observation_size, config.observation_clip), reward_scaler_(config.gamma) {}

std::vector<const StepChunk*> PpoExperience::take(OnPolicyIteration::Segment& segment,
                                                  const PpoConfig& config, IterationTally& tally) {
  tally.streams.insert(segment.stream);
  for (const StepChunk& c : segment.chunks) {
    tally.steps += static_cast<long>(c.steps) * c.envs;
    for (const envs::FinishedEpisode& e : c.finished) {
      tally.returns += e.episode_return;
      ++tally.episodes;
    }
  }
  // A segment that does not continue the stream's last one: its trajectories restart.
  const auto last = last_sequence_.find(segment.stream);
  if (last != last_sequence_.end() && segment.first_sequence != last->second + 1)
    reward_scaler_.forget(segment.stream.group());
  last_sequence_[segment.stream] = segment.first_sequence + segment.chunks.size() - 1;
  std::vector<const StepChunk*> pointers;
  for (StepChunk& c : segment.chunks) {
    filter_.apply(c.raw_observations);
    if (config.reward_normalization) reward_scaler_.apply(segment.stream.group(), c);
    pointers.push_back(&c);
  }
  return pointers;
}

void PpoExperience::capture(TrainerState& s) const {
  s.state["reward_scaler"] = reward_scaler_json(reward_scaler_.state());
  // Where each actor process's chunks stood: a resumed run sees a gap as the whole run would.
  nlohmann::json streams = nlohmann::json::array();
  for (const auto& [stream, sequence] : last_sequence_)
    streams.push_back({stream.actor, stream.epoch, sequence});
  s.state["stream_sequences"] = streams;
}

void PpoExperience::restore(const TrainerState& s, const nn::NetworkFile& policy) {
  std::map<StreamId, uint64_t> last_sequence;
  if (s.state.contains("stream_sequences")) {
    try {
      for (const auto& e : s.state["stream_sequences"])
        last_sequence[{e.at(0).get<uint32_t>(), e.at(1).get<uint64_t>()}] = e.at(2).get<uint64_t>();
    } catch (const std::exception& e) {
      throw InputError(s.where + "/state.json: stream_sequences: " + e.what());
    }
  }
  RewardScaler scaler = reward_scaler_;
  if (s.state.contains("reward_scaler"))
    scaler.restore(reward_scaler_from_json(s.state["reward_scaler"], s.where + "/state.json"));
  reward_scaler_ = std::move(scaler);
  if (policy.observation_filter) filter_ = *policy.observation_filter;
  filter_.set_frozen(false);
  last_sequence_ = std::move(last_sequence);
}

void IterationTally::finish(TrainingProgress& counters, TrainingReport& rep) const {
  counters.env_steps += static_cast<uint64_t>(steps);
  ++counters.iteration;
  ++counters.version;
  rep.iteration = counters.iteration;
  rep.policy_version = counters.version;
  rep.env_steps = counters.env_steps;
  rep.mean_return = episodes > 0 ? returns / episodes : std::nan("");
  rep.episodes = episodes;
  rep.actors = static_cast<uint32_t>(streams.size());
}

void report_update(const PpoStats& stats, TrainingReport& rep) {
  rep.policy_loss = stats.policy_loss;
  rep.value_loss = stats.value_loss;
  rep.entropy = stats.entropy;
  rep.approx_kl = stats.approx_kl;
  rep.clip_fraction = stats.clip_fraction;
  rep.sa_regularizer = stats.regularizer;
  rep.sa_eps = stats.robust_eps;
  rep.sa_seconds = stats.regularizer_seconds;
}

// ---- PpoRole ------------------------------------------------------------------------------

PpoRole::PpoRole(int observation_size, int action_size, const PpoConfig& config, uint64_t seed)
    : learner_(observation_size, action_size, config, seed),
      experience_(observation_size, config),
      observation_size_(observation_size),
      action_size_(action_size) {}

IterationResult PpoRole::train(std::vector<OnPolicyIteration::Segment> segments, double progress,
                               double progress_step, TrainingProgress& counters,
                               const PpoIterationHooks* hooks) {
  // Each segment is consecutive steps of one actor process: GAE and the reward filter per stream.
  IterationTally tally;
  std::vector<PpoBatch> batches;
  const PpoConfig& config = learner_.config();
  for (OnPolicyIteration::Segment& segment : segments) {
    const std::vector<const StepChunk*> chunks = experience_.take(segment, config, tally);
    batches.push_back(make_ppo_batch(chunks, config.gamma, config.gae_lambda, config.reward_clip));
    if (hooks != nullptr && hooks->segment) hooks->segment(segment.chunks);
  }
  PpoBatch batch = concatenate(batches);
  if (hooks != nullptr && hooks->batch) hooks->batch(batch);
  const PpoStats stats = learner_.update(batch, progress, progress_step);
  IterationResult r;
  r.steps = tally.steps;
  tally.finish(counters, r.report);
  report_update(stats, r.report);
  return r;
}

nn::NetworkFile PpoRole::policy_file() const {
  nn::NetworkFile f;
  f.network = learner_.policy().mean;
  f.log_std = learner_.policy().log_std;
  f.observation_filter = experience_.filter();
  return f;
}

void PpoRole::publish(PolicySnapshot& s) const {
  s.kind = kPolicyKind;
  s.policy = policy_file();
  s.value = learner_.value_function();
}

void PpoRole::capture(TrainerState& s) const {
  s.networks["policy"] = policy_file();
  s.networks["value"].network = learner_.value_function();
  const auto optimizers = learner_.optimizers();
  for (int k = 0; k < 3; ++k) s.optimizers[kOptimizerNames[k]] = optimizers[k]->state();
  s.state["rng"] = learner_.rng().state();
  experience_.capture(s);
}

void PpoRole::add_layout(TrainerState& layout) {
  layout.networks["policy"];
  layout.networks["value"];
  for (const char* name : kOptimizerNames) layout.optimizers[name];
}

void PpoRole::restore(const TrainerState& s, const std::string& env) {
  const nn::NetworkFile& policy = s.network("policy");
  const nn::Network& value = s.network("value").network;
  if (policy.network.input_size() != observation_size_ ||
      policy.network.output_size() != action_size_ ||
      static_cast<int>(policy.log_std.size()) != action_size_ ||
      value.input_size() != observation_size_)
    throw InputError(s.where + ": its networks do not fit " + env);
  // Into copies, checked whole before anything of this role changes.
  PpoLearner learner = learner_;
  learner.restore({policy.network, policy.log_std}, value);
  const auto optimizers = learner.optimizers();
  restore_optimizers(s, {{kOptimizerNames[0], optimizers[0]},
                         {kOptimizerNames[1], optimizers[1]},
                         {kOptimizerNames[2], optimizers[2]}});
  // Absent in checkpoints from before it was kept: drawn anew.
  if (s.state.contains("rng")) restore_rng(s, "rng", learner.rng());
  PpoExperience experience = experience_;
  experience.restore(s, policy);
  learner_ = std::move(learner);
  experience_ = std::move(experience);
}

// ---- Trainer's common state ---------------------------------------------------------------

const char* family_name(Family f) { return f == Family::kOnPolicy ? "on-policy" : "off-policy"; }

nlohmann::json Trainer::common_state() const {
  return {{"version", progress_.version},   {"iteration", progress_.iteration},
          {"env_steps", progress_.env_steps}, {"env", env_},
          {"algorithm", name()},              {"policy_kind", policy_kind_name(policy_kind())}};
}

void Trainer::check_common_state(const TrainerState& s) const {
  s.unsigned_field("version");
  s.unsigned_field("iteration");
  s.unsigned_field("env_steps");
  if (s.state.contains("env") && s.string_field("env") != env_)
    throw InputError(s.where + ": a checkpoint of " + s.string_field("env") + ", not " + env_);
  if (s.state.contains("algorithm") && s.string_field("algorithm") != name())
    throw InputError(s.where + ": a checkpoint of " + s.string_field("algorithm") +
                     ", this learner runs " + name());
}

void Trainer::restore_progress(const TrainerState& s) {
  progress_ = {s.unsigned_field("version"), s.unsigned_field("iteration"),
               s.unsigned_field("env_steps")};
}

// ---- Task sizes ----------------------------------------------------------------------------

TaskSizes TaskSizes::of(const TrainerSetup& setup) {
  const std::unique_ptr<envs::Env> env = task_factory(setup.env, setup.victim)(envs::EnvOptions{});
  return {env->observation_size(), env->action_size()};
}

// ---- SinglePolicyTrainer ------------------------------------------------------------------

template <class Role>
SinglePolicyTrainer<Role>::SinglePolicyTrainer(const TrainerSetup& setup, std::string name,
                                               int action_size, Role role)
    : OnPolicyTrainer(setup.env),
      name_(std::move(name)),
      iterations_(checked_iterations(setup)),
      action_size_(action_size),
      role_(std::move(role)),
      training_attack_(setup.training_attack) {}

template <class Role>
PolicySnapshot SinglePolicyTrainer<Role>::snapshot() const {
  PolicySnapshot s;
  s.version = progress_.version;
  s.algorithm = name_;
  role_.publish(s);
  return s;
}

template <class Role>
TrainerState SinglePolicyTrainer<Role>::checkpoint() const {
  TrainerState s;
  s.state.update(common_state());
  s.state["training_attack"] = training_attack_;
  role_.capture(s);
  capture_extra(s);
  return s;
}

template <class Role>
void SinglePolicyTrainer<Role>::restore(const TrainerState& s) {
  check_common_state(s);
  // The role into a copy, then what the trainer adds (checked before it changes anything): a
  // bad checkpoint leaves the trainer as it was.
  Role role = role_;
  role.restore(s, env_);
  restore_extra(s);
  role_ = std::move(role);
  restore_progress(s);
}

template <class Role>
IterationResult SinglePolicyTrainer<Role>::train(std::vector<OnPolicyIteration::Segment> segments) {
  return role_.train(std::move(segments), run_fraction(), 1.0 / iterations_, progress_);
}

template class SinglePolicyTrainer<PpoRole>;
template class SinglePolicyTrainer<RecurrentPpoRole>;

// ---- PpoTrainer ---------------------------------------------------------------------------

PpoTrainer::PpoTrainer(const TrainerSetup& setup, const PpoConfig& config, TaskSizes task)
    : SinglePolicyTrainer(setup, regularized_name(config), task.actions,
                          PpoRole(task.observations, task.actions, config, setup.seed)) {
  if (!setup.victim.victim.empty()) {
    adversary_of_ = {{"victim", setup.victim.victim},
                     {"eps", setup.victim.eps},
                     {"deterministic", setup.victim.deterministic_victim},
                     {"kind", adversary_kind_name(setup.victim.kind)}};
  }
}

std::string PpoTrainer::describe() const {
  const PpoConfig& c = role_.config();
  std::ostringstream out;
  out << name_ << ": " << iterations_ << " iterations of " << c.steps_per_iteration
      << " steps, " << c.epochs << " epochs of " << c.minibatches << " minibatches";
  if (c.regularizer != Regularizer::kNone)
    out << ", kappa " << c.kappa << ", robust eps " << c.robust_eps;
  if (!adversary_of_.is_null())
    out << "; the adversary of " << adversary_of_["victim"].get<std::string>() << " at eps "
        << adversary_of_["eps"].get<double>();
  return out.str();
}

std::unique_ptr<Trainer> make_ppo_trainer(const TrainerSetup& setup, bool regularized) {
  PpoConfig c;
  if (setup.config) c = PpoConfig::from_config(*setup.config);
  const std::string algorithm = regularized ? "sa_ppo" : "ppo";
  // With ~victim, the task is the victim's adversary MDP: this run trains the adversary.
  if (!setup.victim.victim.empty() &&
      (regularized || c.regularizer != Regularizer::kNone || !setup.training_attack.is_null()))
    throw InputError("~victim: the adversary trains with algorithm ppo, unattacked");
  check_regularizer(setup, c, regularized, algorithm, "regularizer");
  c.steps_per_iteration = checked_steps(setup, c.steps_per_iteration);
  return std::make_unique<PpoTrainer>(setup, c, TaskSizes::of(setup));
}

// ---- AtlaTrainer --------------------------------------------------------------------------

namespace {

// The adversary maps a state to one perturbation entry per dimension.
constexpr uint64_t kAdversarySeedMix = 0x6164766572736172ULL;  // "adversar"

}  // namespace

// atla_ppo, atla_sa_ppo_sgld, ...; PA-ATLA: pa_atla_ppo_sgld, pa_atla_ppo_convex; LSTM
// policies: atla_ppo_lstm, atla_sa_ppo_lstm_sgld.
std::string atla_name(const AtlaConfig& c) {
  const std::string solver = c.agent.regularizer == Regularizer::kNone
                                 ? std::string()
                                 : std::string("_") + regularizer_name(c.agent.regularizer);
  if (c.adversary_kind == AdversaryKind::kPolicy) return "pa_atla_ppo" + solver;
  if (c.history_length > 0)
    return c.agent.regularizer == Regularizer::kNone ? "atla_ppo_lstm"
                                                     : "atla_sa_ppo_lstm" + solver;
  return "atla_" + regularized_name(c.agent);
}

namespace {

// Each kind of role: how it is made, its policy kind, and its networks in a snapshot.
template <class Role>
Role make_role(int observations, int actions, const PpoConfig& config, int history, uint64_t seed);

template <>
PpoRole make_role<PpoRole>(int observations, int actions, const PpoConfig& config, int,
                           uint64_t seed) {
  return PpoRole(observations, actions, config, seed);
}

template <>
RecurrentPpoRole make_role<RecurrentPpoRole>(int observations, int actions,
                                             const PpoConfig& config, int history, uint64_t seed) {
  return RecurrentPpoRole(observations, actions, config, history, seed);
}

void put_adversary_value(const PpoRole& adversary, PolicySnapshot& s) {
  s.atla_adversary_value = adversary.value_function();
}

void put_adversary_value(const RecurrentPpoRole& adversary, PolicySnapshot& s) {
  s.atla_adversary_recurrent_value = adversary.value_function();
}

}  // namespace

template <class Role>
BasicAtlaTrainer<Role>::BasicAtlaTrainer(const TrainerSetup& setup, const AtlaConfig& config,
                                         TaskSizes task)
    : OnPolicyTrainer(setup.env),
      name_(atla_name(config)),
      config_(config),
      schedule_(checked_iterations(setup), config.agent_iterations, config.adversary_iterations),
      observation_size_(task.observations),
      action_size_(task.actions),
      agent_(make_role<Role>(observation_size_, action_size_, config.agent,
                             config.history_length, setup.seed)),
      adversary_(make_role<Role>(
          observation_size_,
          config.adversary_kind == AdversaryKind::kState ? observation_size_ : action_size_,
          config.adversary, config.history_length, setup.seed ^ kAdversarySeedMix)) {}

template <class Role>
AtlaRole BasicAtlaTrainer<Role>::role() const {
  const long phase = static_cast<long>(progress_.iteration);
  return phase < schedule_.phases() ? schedule_.role(phase) : AtlaRole::kAgent;
}

template <class Role>
int BasicAtlaTrainer<Role>::rollout_action_size() const {
  // The adversary's rollouts carry its actions: a perturbation per observation entry (SA-RL's)
  // or a direction per action entry (PA-AD's director).
  if (role() == AtlaRole::kAdversary && config_.adversary_kind == AdversaryKind::kState)
    return observation_size_;
  return action_size_;
}

template <class Role>
std::string BasicAtlaTrainer<Role>::describe() const {
  const AtlaConfig& c = config_;
  std::ostringstream out;
  out << name_ << ": " << schedule_.rounds() << " rounds of " << c.agent_iterations
      << " agent and " << c.adversary_iterations << " adversary iterations ("
      << schedule_.phases() << " in all), adversary "
      << (c.adversary_kind == AdversaryKind::kState ? "SA-RL's" : "PA-AD's director") << " at eps "
      << c.eps << ", adversary policy lr "
      << c.adversary.policy_lr << ", value lr " << c.adversary.value_lr << ", entropy "
      << c.adversary.entropy_coeff << ", clip " << c.adversary.clip;
  if (c.history_length > 0)
    out << "; LSTM policies, full-batch epochs over windows of " << c.history_length << " steps";
  return out.str();
}

template <class Role>
PolicySnapshot BasicAtlaTrainer<Role>::snapshot() const {
  PolicySnapshot s;
  s.version = progress_.version;
  s.algorithm = name_;
  agent_.publish(s);
  put_adversary_value(adversary_, s);
  s.atla_role = atla_role_name(role());
  s.atla_adversary = adversary_.policy_file();
  s.atla_eps = config_.eps;
  s.atla_adversary_kind = config_.adversary_kind;
  return s;
}

template <class Role>
TrainerState BasicAtlaTrainer<Role>::checkpoint() const {
  TrainerState s;
  s.state.update(common_state());
  s.state["training_attack"] = nullptr;
  s.state["adversary_of"] = nullptr;
  agent_.capture(s);
  const long phase = static_cast<long>(progress_.iteration);
  const long adversary_done = schedule_.done_before(AtlaRole::kAdversary, phase);
  s.state["atla"] = {{"eps", config_.eps},
                     {"rounds", schedule_.rounds()},
                     {"agent_iterations", config_.agent_iterations},
                     {"adversary_iterations", config_.adversary_iterations},
                     {"agent_iterations_done", schedule_.done_before(AtlaRole::kAgent, phase)},
                     {"adversary_iterations_done", adversary_done},
                     {"adversary", "adversary"},
                     {"adversary_kind", adversary_kind_name(config_.adversary_kind)}};
  // The adversary: a checkpoint of its own (attack optimal serves an MLP one from this
  // directory).
  const bool recurrent = policy_kind() == PolicyKind::kRecurrentGaussian;
  TrainerState& a = s.parts["adversary"];
  a.state.update(nlohmann::json{{"version", progress_.version},
             {"iteration", static_cast<uint64_t>(adversary_done)},
             {"env_steps", progress_.env_steps},
             {"env", env_},
             {"algorithm", recurrent ? "ppo_lstm" : "ppo"},
             {"policy_kind", policy_kind_name(policy_kind())},
             {"training_attack", nullptr},
             {"adversary_of",
              {{"atla", name_},
               {"eps", config_.eps},
               {"kind", adversary_kind_name(config_.adversary_kind)}}}});
  adversary_.capture(a);
  return s;
}

template <class Role>
void BasicAtlaTrainer<Role>::restore(const TrainerState& s) {
  check_common_state(s);
  if (s.parts.count("adversary") == 0)
    throw InputError(s.where + ": not an ATLA checkpoint (no adversary/ beside the agent)");
  // Both read into copies first: a bad adversary leaves the agent as it was.
  Role agent = agent_, adversary = adversary_;
  agent.restore(s, env_);
  adversary.restore(s.part("adversary"), env_);
  agent_ = std::move(agent);
  adversary_ = std::move(adversary);
  restore_progress(s);
}

template <class Role>
IterationResult BasicAtlaTrainer<Role>::train(std::vector<OnPolicyIteration::Segment> segments) {
  // This iteration trains the agent or the adversary, each with its own filter, reward filter
  // and stream history; each policy's progress counts its own iterations only.
  const long phase = static_cast<long>(progress_.iteration);
  const AtlaRole trained = schedule_.role(phase);
  Role& role = trained == AtlaRole::kAdversary ? adversary_ : agent_;
  IterationResult r =
      role.train(std::move(segments), schedule_.progress(phase),
                 1.0 / static_cast<double>(schedule_.total(trained)), progress_);
  r.report.atla_role = atla_role_name(trained);
  const bool director = config_.adversary_kind == AdversaryKind::kPolicy;
  r.note = trained == AtlaRole::kAdversary
               ? (director ? " (PA-ATLA director: the return is the negated task return)"
                           : " (ATLA adversary: the return is the negated task return)")
               : (director ? " (PA-ATLA agent, perturbed through PA-AD's actor by its director)"
                           : " (ATLA agent, perturbed by samples of its adversary)");
  return r;
}

template class BasicAtlaTrainer<PpoRole>;
template class BasicAtlaTrainer<RecurrentPpoRole>;

std::unique_ptr<Trainer> make_atla_trainer(const TrainerSetup& setup, bool regularized,
                                           AdversaryKind kind, bool recurrent) {
  AtlaConfig c;
  // One file holds both policies' settings (config/atla_*/ENV.yaml, config/pa_atla_ppo/ENV.yaml).
  if (setup.config) c = AtlaConfig::from_config(*setup.config);
  const std::string algorithm =
      kind == AdversaryKind::kPolicy
          ? "pa_atla_ppo"
          : std::string(regularized ? "atla_sa_ppo" : "atla_ppo") + (recurrent ? "_lstm" : "");
  if (setup.config && setup.config->has("adversary_kind") && c.adversary_kind != kind)
    (*setup.config)["adversary_kind"].fail(std::string("algorithm ") + algorithm + " trains " +
                                           adversary_kind_name(kind) + "'s adversary");
  c.adversary_kind = kind;
  if (!recurrent && c.history_length > 0)
    (*setup.config)["history_length"].fail("algorithm " + algorithm +
                                           " trains MLP policies; use " + algorithm + "_lstm");
  if (recurrent && c.history_length == 0) c.history_length = 100;  // the reference's
  check_regularizer(setup, c.agent, regularized, algorithm, "agent.regularizer");
  if (recurrent && c.agent.regularizer != Regularizer::kNone &&
      c.agent.regularizer != Regularizer::kSgld)
    throw InputError(setup.config_name() + ": agent.regularizer: recurrent policies take sgld only");
  c.agent.steps_per_iteration = checked_steps(setup, c.agent.steps_per_iteration);
  c.adversary.steps_per_iteration = c.agent.steps_per_iteration;
  if (!setup.victim.victim.empty() || !setup.training_attack.is_null())
    throw InputError("~algorithm " + algorithm +
                     ": ATLA trains its own adversary (no ~victim, no ~training_attack)");
  if (recurrent)
    return std::make_unique<BasicAtlaTrainer<RecurrentPpoRole>>(setup, c, TaskSizes::of(setup));
  return std::make_unique<AtlaTrainer>(setup, c, TaskSizes::of(setup));
}

}  // namespace sa_rl::algorithms
