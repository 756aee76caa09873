<launch>
  <!-- Trains the Robust Sarsa critic of a checkpoint's frozen policy (tool rs_train: TD loss +
       lambda_RS * the CROWN-IBP bound of the action-ball robustness loss) and saves it, so that
       one critic serves many rs / rs_mad attack runs (evaluate.launch rs_critic:=...). Ends by itself.
       Example: roslaunch sa_rl rs_train.launch checkpoint:=$PWD/out/runs/ppo_hopper_seed0 env:=Hopper-v3 out:=$PWD/critic.json -->
  <arg name="checkpoint" doc="checkpoint directory written by the learner (policy.json, state.json)"/>
  <arg name="env" doc="task name (must be the checkpoint's), e.g. Hopper-v3"/>
  <arg name="out" doc="critic file to write (network JSON, written atomically; OUT.report.json beside it)"/>
  <arg name="eps" default="0.05" doc="action-ball radius of the robustness loss (the reference's sarsa eps)"/>
  <arg name="lambda" default="1.0" doc="weight of the robustness loss, lambda_RS"/>
  <arg name="iterations" default="50" doc="collection + training rounds"/>
  <arg name="steps" default="2048" doc="env steps per round over 4 env copies (a multiple of 4, >= 64)"/>
  <arg name="seed" default="0" doc="seed of the rollouts and of the critic"/>
  <arg name="deterministic" default="false" doc="collect with the policy's mean action instead of sampling"/>

  <arg name="options" value="--checkpoint $(arg checkpoint) --env $(arg env) --out $(arg out) --eps $(arg eps) --lambda $(arg lambda) --iterations $(arg iterations) --steps $(arg steps) --seed $(arg seed)"/>
  <node if="$(arg deterministic)" pkg="sa_rl" type="rs_train" name="rs_train" required="true" output="screen"
        args="$(arg options) --deterministic"/>
  <node unless="$(arg deterministic)" pkg="sa_rl" type="rs_train" name="rs_train" required="true" output="screen"
        args="$(arg options)"/>
</launch>
