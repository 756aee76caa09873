<!-- InvertedPendulum, authored for sa_rl from the figures of Gym's InvertedPendulum-v2
     (shared/specs/gym_mujoco_envs.md §7). No geom collides (contype 0). -->
<mujoco model="inverted_pendulum">
  <compiler inertiafromgeom="true"/>
  <option timestep="0.02" integrator="RK4" gravity="0 0 -9.81"/>
  <!-- nstack as in Gym's file. No contacts and 2 joint limits: small constraint buffers; MuJoCo's
       defaults (njmax 500) make mjData 3 MB, which mj_resetData clears on every reset (30 us). -->
  <size njmax="50" nconmax="10" nstack="3000"/>
  <default>
    <joint armature="0" damping="1" limited="true"/>
    <geom contype="0" friction="1 0.1 0.1"/>
  </default>
  <worldbody>
    <geom name="rail" type="capsule" pos="0 0 0" quat="0.707 0 0.707 0" size="0.02 1"/>
    <body name="cart" pos="0 0 0">
      <joint name="slider" type="slide" axis="1 0 0" pos="0 0 0" range="-1 1"/>
      <geom name="cart" type="capsule" pos="0 0 0" quat="0.707 0 0.707 0" size="0.1 0.1"/>
      <body name="pole" pos="0 0 0">
        <joint name="hinge" type="hinge" axis="0 1 0" pos="0 0 0" range="-90 90"/>
        <geom name="cpole" type="capsule" fromto="0 0 0 0.001 0 0.6" size="0.049 0.3"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- ctrllimited made explicit: MuJoCo 2.2 refuses a ctrlrange without it. -->
    <motor name="slide" joint="slider" gear="100" ctrllimited="true" ctrlrange="-3 3"/>
  </actuator>
</mujoco>
