<launch>
  <!-- Trains the learned ("optimal") adversary of a fixed victim (Lemma 1; ATLA's optimal attack):
       PPO through the usual training graph on the victim's adversary MDP. The actors step the task
       with the frozen victim acting on s + eps * hardtanh(a), a the adversary's sampled action
       (its log-prob travels in the Rollout), reward = -(task reward); the learner trains the
       adversary. The result, OUT_DIR/policy.json (network and its filter), is attack optimal's
       ~adversary_policy (evaluate.launch attack:=optimal adversary_policy:=OUT_DIR).
       Example: roslaunch sa_rl adversary_train.launch checkpoint:=models/agents/ppo_hopper_seed2
                env:=Hopper-v3 eps:=0.075 out_dir:=/tmp/adversary -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key: a file of 64 hex digits that only its owner may read (mode 600); empty: ROS_HOME/sa_rl/keys/HOST_PORT.key of the master, created on first use; on a graph of several hosts give every host a copy of the same file"/>
  <arg name="checkpoint" doc="the victim: a PPO-family checkpoint (Gaussian policy with its observation filter), a DDPG one, or a DQN one (kind:=paad on MinAtar: the Atari director)"/>
  <arg name="env" doc="the victim's task, e.g. Hopper-v3"/>
  <arg name="eps" doc="the adversary's budget (l-inf, the victim's normalized observations; > 0)"/>
  <arg name="kind" default="sa_rl" doc="the learned adversary: sa_rl (SA-RL's/ATLA's, a perturbation per state dimension; attack optimal) or paad (PA-AD's director, a direction in the victim's action space turned into the perturbation by PA-AD's actor; attack paad)"/>
  <arg name="kind_checked" value="$(eval kind if kind in ('sa_rl', 'paad') else int('kind:=' + kind + ' refused: expected sa_rl or paad'))"/>
  <arg name="config" default="$(eval find('sa_rl') + ('/config/paad_director/' if kind == 'paad' else '/config/optimal_adversary/') + arg('env').replace('/', '_') + '.yaml')" doc="the adversary's PPO settings (default config/optimal_adversary/ENV.yaml, kind:=paad config/paad_director/ENV.yaml)"/>
  <arg name="iterations" default="$(eval 976 if kind == 'paad' else 488)" doc="PPO iterations of the adversary (the references: 488 for SA-RL on Hopper and Walker2d, ~1M steps; 976 for PA-AD, ~2M)"/>
  <arg name="steps_per_iteration" default="2048" doc="env steps per iteration"/>
  <arg name="deterministic_victim" default="true" doc="the victim acts with its mean action (the reference's default); false: samples"/>
  <arg name="actors" default="1" doc="actor nodes"/>
  <arg name="seed" default="0" doc="seed of the learner; actor i uses seed + i"/>
  <arg name="out_dir" default="" doc="checkpoint directory of the adversary (empty: none)"/>
  <arg name="resume" default="false" doc="continue from the checkpoint in out_dir"/>
  <arg name="record" default="false" doc="record the training topics to out_dir/train.bag"/>
  <arg name="exit_when_done" default="true" doc="end the launch after the last iteration"/>
  <arg name="in_process" default="false" doc="learner and actor 0 as nodelets in one manager"/>
  <arg name="eps_checked" value="$(eval float(eps) if float(eps) > 0 else float('eps:=' + str(eps) + ' refused: expected a number > 0'))"/>

  <include file="$(find sa_rl)/launch/train.launch">
    <arg name="auth" value="$(arg auth)"/>
    <arg name="auth_key_file" value="$(arg auth_key_file)"/>
    <arg name="algo" value="ppo"/>
    <arg name="env" value="$(arg env)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="victim" value="$(arg checkpoint)"/>
    <arg name="victim_eps" value="$(arg eps_checked)"/>
    <arg name="victim_deterministic" value="$(arg deterministic_victim)"/>
    <arg name="victim_kind" value="$(arg kind_checked)"/>
    <arg name="iterations" value="$(arg iterations)"/>
    <arg name="steps_per_iteration" value="$(arg steps_per_iteration)"/>
    <arg name="actors" value="$(arg actors)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="out_dir" value="$(arg out_dir)"/>
    <arg name="resume" value="$(arg resume)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="exit_when_done" value="$(arg exit_when_done)"/>
    <arg name="in_process" value="$(arg in_process)"/>
  </include>
</launch>
