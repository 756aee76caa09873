<launch>
  <!-- Training graph: learner + actors (+ adversary when training under attack) + certifier.
       Example: roslaunch sa_rl train.launch env:=Hopper-v3 actors:=2 iterations:=976 out_dir:=/tmp/run -->
  <arg name="algo" default="ppo" doc="learning algorithm: ppo or sa_ppo"/>
  <arg name="solver" default="sgld" doc="sa_ppo's regularizer solver: sgld or convex"/>
  <arg name="env" default="InvertedPendulum-v2" doc="task name, e.g. Hopper-v3"/>
  <arg name="config_dir" value="$(eval 'ppo' if algo == 'ppo' else 'sa_ppo_' + solver)"/>
  <arg name="config" default="$(find sa_rl)/config/$(arg config_dir)/$(arg env).yaml"
       doc="YAML settings; default config/ppo/ENV.yaml, or config/sa_ppo_SOLVER/ENV.yaml for sa_ppo"/>
  <arg name="actors" default="1" doc="number of actor nodes: 1 to 4"/>
  <arg name="envs_per_actor" default="4" doc="vectorized env copies per actor"/>
  <arg name="steps_per_iteration" default="1024" doc="env steps per learner iteration, split evenly over the actors"/>
  <arg name="iterations" default="100" doc="learner iterations (learning-rate annealing and ETA)"/>
  <arg name="seed" default="0" doc="seed of the learner; actor i uses seed + i"/>
  <arg name="attack" default="none" doc="perturb the actors' observations during training (adversarial training baselines): none, random, critic or mad"/>
  <arg name="eps" default="0.0" doc="attack budget (l-inf, normalized observations); also the certifier's eps when > 0"/>
  <arg name="in_process" default="false" doc="run the learner, actor 0 and the adversary (when attacking) as nodelets in one manager: actor 0's rollouts reach the learner by pointer (services still use loopback TCP)"/>
  <arg name="record" default="false" doc="record rollouts, policy, train stats and certificates to out_dir/train.bag"/>
  <arg name="out_dir" default="" doc="checkpoint directory (and the bag's); empty: no checkpoints"/>
  <arg name="resume" default="false" doc="continue from the checkpoint in out_dir"/>
  <arg name="exit_when_done" default="true" doc="end the launch after the last iteration (false: keep the graph up)"/>
  <arg name="respawn" default="true" doc="restart a dead actor, adversary or certifier after 1 s; the learner grants the restarted actor steps again"/>
  <arg name="checkpoint_every" default="1" doc="checkpoint every N iterations (with out_dir); resume:=true then loses at most N"/>

  <!-- Private by default: every node binds loopback unless ROS_IP or ROS_HOSTNAME say otherwise. -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>

  <arg name="steps_per_actor" value="$(eval int(arg('steps_per_iteration')) // int(arg('actors')))"/>
  <!-- the node name on the learner's subscription: in a nodelet manager, the manager's -->
  <arg name="learner" value="$(eval 'manager' if in_process else 'learner')"/>
  <arg name="cert_eps" value="$(eval 0.075 if float(arg('eps')) == 0 else float(arg('eps')))"/>

  <node if="$(arg in_process)" pkg="nodelet" type="nodelet" name="manager" args="manager" output="screen" required="true">
    <param name="num_worker_threads" value="4"/>
  </node>
  <node pkg="$(eval 'nodelet' if in_process else 'sa_rl')" type="$(eval 'nodelet' if in_process else 'learner_node')"
        args="$(eval 'load sa_rl/Learner manager' if in_process else '')" name="learner" output="screen" required="true">
    <param name="env" value="$(arg env)"/>
    <param name="config" value="$(arg config)"/>
    <param name="iterations" value="$(arg iterations)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="steps_per_iteration" value="$(eval int(arg('steps_per_actor')) * int(arg('actors')))"/>
    <param name="checkpoint_dir" value="$(arg out_dir)"/>
    <param name="resume" value="$(arg resume)"/>
    <param name="checkpoint_every" value="$(arg checkpoint_every)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
  </node>

  <include if="$(eval attack != 'none')" file="$(find sa_rl)/launch/adversary.launch">
    <arg name="seed" value="$(arg seed)"/>
    <arg name="nodelet_manager" value="$(eval 'manager' if in_process else '')"/>
    <arg name="respawn" value="$(arg respawn)"/>
  </include>

  <include file="$(find sa_rl)/launch/actor.launch" pass_all_args="true">
    <arg name="actor_id" value="0"/>
  </include>
  <include if="$(eval int(actors) >= 2)" file="$(find sa_rl)/launch/actor.launch" pass_all_args="true">
    <arg name="actor_id" value="1"/>
    <arg name="in_process" value="false"/>
  </include>
  <include if="$(eval int(actors) >= 3)" file="$(find sa_rl)/launch/actor.launch" pass_all_args="true">
    <arg name="actor_id" value="2"/>
    <arg name="in_process" value="false"/>
  </include>
  <include if="$(eval int(actors) >= 4)" file="$(find sa_rl)/launch/actor.launch" pass_all_args="true">
    <arg name="actor_id" value="3"/>
    <arg name="in_process" value="false"/>
  </include>

  <include file="$(find sa_rl)/launch/certifier.launch">
    <arg name="eps" value="$(arg cert_eps)"/>
    <arg name="respawn" value="$(arg respawn)"/>
  </include>

  <node if="$(arg record)" pkg="rosbag" type="record" name="record"
        args="-O $(arg out_dir)/train.bag /rollouts /policy /train_stats /certificate /episodes"/>
</launch>
