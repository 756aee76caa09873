<launch>
  <!-- Training graph: learner + actors (+ adversary when training under attack) + certifier.
       Example: roslaunch sa_rl train.launch env:=Hopper-v3 actors:=2 iterations:=976 out_dir:=/tmp/run
                roslaunch sa_rl train.launch algo:=sa_ddpg solver:=convex env:=Hopper-v3 out_dir:=/tmp/run
                roslaunch sa_rl train.launch algo:=dqn env:=MinAtar/Breakout-v1 out_dir:=/tmp/run -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key: a file of 64 hex digits that only its owner may read (mode 600); empty: ROS_HOME/sa_rl/keys/HOST_PORT.key of the master, created on first use; on a graph of several hosts give every host a copy of the same file"/>
  <arg name="algo" default="ppo" doc="learning algorithm: ppo or sa_ppo (on-policy), atla_ppo or atla_sa_ppo (on-policy, the agent alternating with its learned adversary; config/atla_*/ENV.yaml holds both), pa_atla_ppo (ATLA against PA-AD's director, with SA-PPO's regularizer; config/pa_atla_ppo), wocar_ppo (on-policy: WocaR-PPO, its worst-attack value and SA-PPO's regularizer, the solver in its config), ppo_lstm or sa_ppo_lstm (on-policy, an LSTM policy and value; sa_: SA-PPO's regularizer, sgld), atla_ppo_lstm or atla_sa_ppo_lstm (ATLA with an LSTM agent and an LSTM adversary), ddpg or sa_ddpg (off-policy, continuous actions), dqn or sa_dqn (off-policy, discrete actions: MinAtar)"/>
  <arg name="solver" default="sgld" doc="the regularizer's solver: sgld or convex (sa_ppo, sa_ddpg), pgd or convex (sa_dqn)"/>
  <arg name="env" default="InvertedPendulum-v2" doc="task name, e.g. Hopper-v3 or MinAtar/Breakout-v1"/>
  <arg name="discrete" value="$(eval algo in ('dqn', 'sa_dqn'))"/>
  <arg name="off_policy" value="$(eval algo in ('ddpg', 'sa_ddpg', 'dqn', 'sa_dqn'))"/>
  <arg name="config_dir" value="$(eval algo if algo in ('ppo', 'ddpg', 'dqn', 'atla_ppo', 'pa_atla_ppo', 'wocar_ppo', 'ppo_lstm', 'atla_ppo_lstm') else algo + '_' + solver)"/>
  <!-- Config files are named by task; MinAtar/Breakout-v1 -> MinAtar_Breakout-v1.yaml -->
  <arg name="env_file" value="$(eval arg('env').replace('/', '_'))"/>
  <arg name="config" default="$(find sa_rl)/config/$(arg config_dir)/$(arg env_file).yaml"
       doc="YAML settings; default config/ALGO/ENV.yaml (ppo, ddpg, dqn, atla_ppo, pa_atla_ppo, wocar_ppo, ppo_lstm, atla_ppo_lstm) or config/ALGO_SOLVER/ENV.yaml (sa_*, atla_sa_ppo, sa_ppo_lstm, atla_sa_ppo_lstm), a '/' in ENV written '_'"/>
  <arg name="actor_launch_prefix" default="" doc="a command that runs each actor process (actors that are nodes), e.g. $(find sa_rl)/test/ros/in_netns.sh to put them in a network namespace as on another host (scripts/bench_capacity.py --netns); empty: none"/>
  <arg name="actors" default="1" doc="number of actor nodes (1 or more); on-policy, the learner splits each iteration's steps over them in whole env copies (1024 steps, 3 actors of 4 copies: 344, 340, 340)"/>
  <arg name="envs_per_actor" default="0" doc="vectorized env copies per actor; 0: 4 on-policy, 1 off-policy (the DDPG reference steps one env)"/>
  <arg name="envs" value="$(eval int(envs_per_actor) if int(envs_per_actor) > 0 else (1 if off_policy else 4))"/>
  <arg name="chunk_steps" default="16" doc="off-policy: env steps per copy in each rollout chunk (the unit of the learner's step credits)"/>
  <arg name="total_steps" default="0" doc="off-policy: env steps of the run; 0: the config's total_steps"/>
  <arg name="steps_per_iteration" default="1024" doc="env steps per learner iteration (on-policy: a multiple of the env copies per actor), split over the live actors in whole env copies"/>
  <arg name="iterations" default="100" doc="learner iterations (learning-rate annealing and ETA); ATLA: rounds, each the config's agent_iterations then adversary_iterations"/>
  <arg name="seed" default="0" doc="seed of the learner; actor i uses seed + i"/>
  <arg name="attack" default="none" doc="perturb the actors' observations during training (adversarial training baselines): none, random, critic or mad"/>
  <arg name="attack_ratio" default="1.0" doc="with attack: the fraction of training steps attacked, each step with this probability (the reference's --attack-ratio; its author notes 1.0 sometimes diverges, 0.5 is the other baseline); PPO only"/>
  <arg name="eps" default="0.0" doc="attack budget (l-inf, normalized observations; DDPG: in units of the state std; DQN: in [0, 1] cell units); also the certifier's eps when > 0 (DQN: required for a certificate)"/>
  <arg name="in_process" default="false" doc="run the learner, actor 0 and the adversary (when attacking) as nodelets in one manager: actor 0's rollouts reach the learner by pointer, its perturb calls reach the adversary as direct calls (see local_perturb)"/>
  <arg name="local_perturb" default="true" doc="with in_process and an attack: actor 0 calls the adversary nodelet in its manager directly; false: over loopback TCP, as roscpp serves every service call"/>
  <arg name="record" default="false" doc="record rollouts, policy, train stats and certificates to out_dir/train.bag (the learner waits for the recorder: the bag holds every iteration)"/>
  <arg name="start_after_subscribers" default="0" doc="the learner admits actors only once train_stats has this many subscribers besides the recorder (a test or tool that must see every iteration); it stops with an error after start_timeout"/>
  <arg name="start_timeout" default="60" doc="seconds the learner waits for start_after_subscribers"/>
  <arg name="out_dir" default="" doc="checkpoint directory (and the bag's); empty: no checkpoints"/>
  <arg name="resume" default="false" doc="continue from the checkpoint in out_dir"/>
  <arg name="exit_when_done" default="true" doc="end the launch after the last iteration (false: keep the graph up)"/>
  <arg name="respawn" default="true" doc="restart a dead actor, adversary or certifier after 1 s; the learner grants the restarted actor steps again"/>
  <arg name="victim" default="" doc="train the adversary of this victim (a PPO checkpoint directory) instead of an agent: the task becomes the victim's adversary MDP (see adversary_train.launch, which sets it)"/>
  <arg name="victim_eps" default="0.0" doc="with victim: the adversary's budget (l-inf, the victim's normalized observations)"/>
  <arg name="victim_kind" default="sa_rl" doc="with victim: how the adversary acts, sa_rl (a perturbation per state dimension, the SA-RL/ATLA adversary) or paad (PA-AD: a direction in the victim's action space, turned into the perturbation by PA-AD's actor)"/>
  <arg name="victim_deterministic" default="true" doc="with victim: the victim acts with its mean action (the reference's default), false: samples"/>
  <arg name="checkpoint_every" default="0" doc="checkpoint every N iterations (off-policy: policy versions) with out_dir; resume:=true then loses at most N; 0: 1 on-policy, 100 off-policy"/>

  <!-- Private by default: every node binds loopback unless ROS_IP or ROS_HOSTNAME say otherwise. -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>

  <!-- Refused here, before any node starts: roslaunch prints the message inside the failed eval. -->
  <arg name="actors_checked" value="$(eval int(actors) if int(actors) >= 1 else int('actors:=' + str(actors) + ' refused: expected an integer >= 1'))"/>
  <arg name="steps_checked" value="$(eval int(steps_per_iteration) if off_policy or int(steps_per_iteration) % int(envs) == 0 else int('steps_per_iteration:=' + str(steps_per_iteration) + ' refused: expected a multiple of the ' + str(envs) + ' env copies per actor'))"/>
  <!-- An actor's share in streaming mode, in whole copies (on-policy actors collect what they are granted). -->
  <arg name="steps_per_actor" value="$(eval max(1, int(steps_per_iteration) // int(envs) // int(actors)) * int(envs))"/>
  <!-- the node name on the learner's subscription: in a nodelet manager, the manager's -->
  <arg name="learner" value="$(eval 'manager' if in_process else 'learner')"/>
  <!-- The certificate's eps: the attack's, else the paper's for the task (Table 2's for DDPG). -->
  <arg name="ddpg_eps" value="$(eval {'Ant-v3': 0.2, 'Hopper-v3': 0.075, 'InvertedPendulum-v2': 0.3, 'Reacher-v2': 1.5, 'Walker2d-v3': 0.05}.get(arg('env'), 0.075))"/>
  <arg name="cert_eps" value="$(eval float(arg('eps')) if float(arg('eps')) > 0 else (0.0 if discrete else (float(arg('ddpg_eps')) if off_policy else 0.075)))"/>
  <arg name="every" value="$(eval int(checkpoint_every) if int(checkpoint_every) > 0 else (100 if off_policy else 1))"/>

  <node if="$(arg in_process)" pkg="sa_rl" type="nodelet_manager" name="manager" output="screen" required="true">
    <param name="num_worker_threads" value="4"/>
  </node>
  <node pkg="$(eval 'nodelet' if in_process else 'sa_rl')" type="$(eval 'nodelet' if in_process else 'learner_node')"
        args="$(eval 'load sa_rl/Learner manager' if in_process else '')" name="learner" output="screen" required="true">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg auth_key_file)"/>
    <param name="algorithm" value="$(arg algo)"/>
    <param name="env" value="$(arg env)"/>
    <param name="config" value="$(arg config)"/>
    <param name="iterations" value="$(arg iterations)"/>
    <param name="total_steps" value="$(arg total_steps)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="steps_per_iteration" value="$(arg steps_checked)"/>
    <param name="checkpoint_dir" value="$(arg out_dir)"/>
    <param name="resume" value="$(arg resume)"/>
    <param name="checkpoint_every" value="$(arg every)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="training_attack" value="$(arg attack)"/>
    <param name="training_attack_eps" value="$(arg eps)"/>
    <param name="training_attack_ratio" value="$(arg attack_ratio)"/>
    <param name="victim" value="$(arg victim)"/>
    <param name="victim_eps" value="$(arg victim_eps)"/>
    <param name="victim_deterministic" value="$(arg victim_deterministic)"/>
    <param name="victim_kind" value="$(arg victim_kind)"/>
    <param name="start_after_subscribers" value="$(eval int(start_after_subscribers) + (1 if record else 0))"/>
    <param name="start_timeout" value="$(arg start_timeout)"/>
  </node>

  <include if="$(eval attack != 'none')" file="$(find sa_rl)/launch/adversary.launch">
    <arg name="auth" value="$(arg auth)"/>
    <arg name="auth_key_file" value="$(arg auth_key_file)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="nodelet_manager" value="$(eval 'manager' if in_process else '')"/>
    <arg name="respawn" value="$(arg respawn)"/>
  </include>

  <include file="$(find sa_rl)/launch/actors.launch" pass_all_args="true"/>

  <!-- DQN: the certified action rate at eps (IBP, as the reference certifies), when eps > 0 -->
  <!-- (an adversary's policy is not certified: its outputs are perturbations, not actions) -->
  <include if="$(eval float(arg('cert_eps')) > 0 and not victim)" file="$(find sa_rl)/launch/certifier.launch">
    <arg name="auth" value="$(arg auth)"/>
    <arg name="auth_key_file" value="$(arg auth_key_file)"/>
    <arg name="eps" value="$(arg cert_eps)"/>
    <arg if="$(arg off_policy)" name="method" value="ibp"/>
    <arg name="respawn" value="$(arg respawn)"/>
  </include>

  <!-- The bag lives in out_dir, which the learner creates only at its first checkpoint. -->
  <node if="$(arg record)" pkg="rosbag" type="record" name="record"
        launch-prefix="bash -c 'mkdir -p &quot;$(arg out_dir)&quot; &amp;&amp; exec &quot;$0&quot; &quot;$@&quot;'"
        args="-O $(arg out_dir)/train.bag /rollouts /policy /train_stats /certificate /episodes /step_credits"/>
</launch>
