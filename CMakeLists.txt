cmake_minimum_required(VERSION 3.16)
project(sa_rl CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Binaries are built on the machine that runs them (./sarl setup), so tuning for it is safe.
option(SA_RL_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
if(SA_RL_NATIVE)
  add_compile_options(-march=native)
endif()
# -Wno-maybe-uninitialized: GCC 12 false positives inside its AVX-512 intrinsics, reached via Eigen.
add_compile_options(-Wall -Wextra -Wno-maybe-uninitialized)

find_package(catkin REQUIRED COMPONENTS
  diagnostic_msgs diagnostic_updater message_generation nodelet pluginlib rosbag roscpp std_msgs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(mujoco REQUIRED)

# ---- messages and services (documented in docs/formats.md, "Messages and services") -----------------
add_message_files(FILES
  ActorStatus.msg
  Auth.msg
  Certificate.msg
  EpisodeStats.msg
  NetworkParams.msg
  ObservationFilterState.msg
  PolicyParams.msg
  Rollout.msg
  StepCredits.msg
  TrainStats.msg
)
add_service_files(FILES
  Certify.srv
  LoadCheckpoint.srv
  Perturb.srv
  SaveCheckpoint.srv
)
generate_messages(DEPENDENCIES std_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES sa_rl_core sa_rl_ros
  CATKIN_DEPENDS diagnostic_msgs diagnostic_updater message_runtime nodelet pluginlib rosbag roscpp std_msgs
)

# ---- the learning core: no ROS ----------------------------------------------------------------
add_library(sa_rl_core
  src/algorithms/actor_registry.cpp
  src/algorithms/adversary_mdp.cpp
  src/algorithms/atla.cpp
  src/algorithms/checkpoint.cpp
  src/algorithms/collectors.cpp
  src/algorithms/ddpg.cpp
  src/algorithms/dqn.cpp
  src/algorithms/exploration.cpp
  src/algorithms/gae.cpp
  src/algorithms/learner_coordinator.cpp
  src/algorithms/minibatches.cpp
  src/algorithms/off_policy.cpp
  src/algorithms/off_policy_coordinator.cpp
  src/algorithms/off_policy_keys.cpp
  src/algorithms/off_policy_trainer.cpp
  src/algorithms/on_policy_coordinator.cpp
  src/algorithms/on_policy_iteration.cpp
  src/algorithms/ppo.cpp
  src/algorithms/recurrent_ppo.cpp
  src/algorithms/recurrent_ppo_trainer.cpp
  src/algorithms/ppo_trainer.cpp
  src/algorithms/prioritized_replay.cpp
  src/algorithms/rate_limiter.cpp
  src/algorithms/regularizer.cpp
  src/algorithms/replay_buffer.cpp
  src/algorithms/robust_sarsa.cpp
  src/algorithms/trainer_registry.cpp
  src/algorithms/trainer_state.cpp
  src/algorithms/training_report.cpp
  src/algorithms/wocar.cpp
  src/algorithms/wocar_trainer.cpp
  src/attacks/attack.cpp
  src/attacks/ball_search.cpp
  src/attacks/paad.cpp
  src/bounds/bounds.cpp
  src/bounds/alpha_crown.cpp
  src/bounds/certificates.cpp
  src/common/atomic_file.cpp
  src/common/auth.cpp
  src/common/background_writer.cpp
  src/common/cli.cpp
  src/common/config.cpp
  src/common/csv.cpp
  src/common/image.cpp
  src/common/log.cpp
  src/common/rng.cpp
  src/common/stats.cpp
  src/common/thread_pool.cpp
  src/envs/env.cpp
  src/envs/minatar/asterix.cpp
  src/envs/minatar/breakout.cpp
  src/envs/minatar/freeway.cpp
  src/envs/minatar/minatar_env.cpp
  src/envs/minatar/seaquest.cpp
  src/envs/minatar/space_invaders.cpp
  src/envs/mujoco_env.cpp
  src/envs/render_planes.cpp
  src/envs/start_ordered_episodes.cpp
  src/envs/tasks.cpp
  src/envs/vector_env.cpp
  src/nn/distributions.cpp
  src/nn/losses.cpp
  src/nn/lstm.cpp
  src/nn/network.cpp
  src/nn/network_json.cpp
  src/nn/observation_filter.cpp
  src/nn/recurrent_network.cpp
  src/nn/optimizer.cpp
  src/nn/tape.cpp
  src/nn/tape_conv.cpp
  src/samdp/samdp.cpp
  src/samdp/solver.cpp
)
target_include_directories(sa_rl_core PUBLIC include)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED)
target_link_libraries(sa_rl_core PUBLIC Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json mujoco::mujoco
  Threads::Threads ZLIB::ZLIB OpenSSL::Crypto ${CMAKE_DL_LIBS})
# Where the MJCF models are found unless EnvOptions or $SA_RL_MODEL_DIR say otherwise.
target_compile_definitions(sa_rl_core PRIVATE SA_RL_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/models")
# Optimizer loops take square roots of values >= 0: without errno, GCC vectorizes them (square
# roots are correctly rounded either way, so results do not change).
set_source_files_properties(src/nn/optimizer.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)

# ---- the ROS side: conversions between core types and messages (nodes build on it) -------------
include_directories(SYSTEM ${catkin_INCLUDE_DIRS})
add_library(sa_rl_ros
  src/ros/actor.cpp
  src/ros/auth.cpp
  src/ros/adversary.cpp
  src/ros/certifier.cpp
  src/ros/conversions.cpp
  src/ros/evaluator.cpp
  src/ros/learner.cpp
  src/ros/local_service.cpp
  src/ros/policy_history.cpp
  src/ros/process.cpp
  src/ros/rejections.cpp
)
target_include_directories(sa_rl_ros PUBLIC include)
target_link_libraries(sa_rl_ros PUBLIC sa_rl_core ${catkin_LIBRARIES})
add_dependencies(sa_rl_ros ${${PROJECT_NAME}_EXPORTED_TARGETS})

# Each node class runs as a node (an executable) and as a nodelet (nodelet_plugins.xml).
add_executable(adversary_node src/ros/adversary_node.cpp)
target_link_libraries(adversary_node sa_rl_ros)
add_executable(certifier_node src/ros/certifier_node.cpp)
target_link_libraries(certifier_node sa_rl_ros)
add_executable(actor_node src/ros/actor_node.cpp)
target_link_libraries(actor_node sa_rl_ros)
add_executable(learner_node src/ros/learner_node.cpp)
target_link_libraries(learner_node sa_rl_ros)
add_executable(evaluator_node src/ros/evaluator_node.cpp)
target_link_libraries(evaluator_node sa_rl_ros)
add_library(sa_rl_nodelets src/ros/nodelets.cpp)
target_link_libraries(sa_rl_nodelets sa_rl_ros)
# The launch files' nodelet manager (src/ros/nodelet_manager.cpp: instrumented with the rest).
add_executable(nodelet_manager src/ros/nodelet_manager.cpp)
target_link_libraries(nodelet_manager sa_rl_ros)

# ---- tools ------------------------------------------------------------------------------------
add_executable(samdp_solve src/tools/samdp_solve.cpp)
target_link_libraries(samdp_solve sa_rl_core)
add_executable(sarl_env src/tools/sarl_env.cpp)
target_link_libraries(sarl_env sa_rl_core)
add_executable(rs_train src/tools/rs_train.cpp)
target_link_libraries(rs_train sa_rl_core)
add_executable(certify_tool src/tools/certify_tool.cpp)
target_link_libraries(certify_tool sa_rl_core)
add_executable(state_stats src/tools/state_stats.cpp)
target_link_libraries(state_stats sa_rl_core)
# MuJoCo's renderer in an offscreen GL context (GLFW, Mesa): pictures only, apart from the core.
find_package(glfw3 3.3 REQUIRED)
find_package(OpenGL REQUIRED)
add_library(sa_rl_render src/render/mujoco_renderer.cpp)
target_include_directories(sa_rl_render PUBLIC include)
target_link_libraries(sa_rl_render PUBLIC sa_rl_core glfw OpenGL::GL)
add_executable(render_episode src/tools/render_episode.cpp)
target_link_libraries(render_episode sa_rl_ros sa_rl_render)

# ---- install space (catkin_make install): nodes, nodelets, tools, scripts, launch, config, models
install(TARGETS actor_node adversary_node certifier_node certify_tool evaluator_node learner_node
  nodelet_manager render_episode rs_train samdp_solve sarl_env state_stats
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# Libraries in the global lib/: nodelet_plugins.xml names lib/libsa_rl_nodelets, and the core
# finds the installed models from its own place (<prefix>/lib -> <prefix>/share/sa_rl/models).
install(TARGETS sa_rl_core sa_rl_nodelets sa_rl_render sa_rl_ros
  ARCHIVE DESTINATION ${CATKIN_GLOBAL_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_GLOBAL_LIB_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY config launch migration_rules models DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
catkin_install_python(PROGRAMS scripts/attack_sweep.py scripts/bag_report.py scripts/bench_capacity.py scripts/bench_graph.py
  scripts/bench_report.py scripts/graph_key.py scripts/plot_samdp.py scripts/results_doc.py scripts/results_table.py
  scripts/ship_agent.py scripts/signed_call.py scripts/summary_table.py scripts/test_summary.py scripts/train_report.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(FILES scripts/sarl_common.py scripts/reproduce_common.sh DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(PROGRAMS scripts/choose_eps.py scripts/demo.sh scripts/demo_samdp.sh scripts/reproduce_table1.sh
  scripts/reproduce_table2.sh scripts/reproduce_table3.sh
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# `sarl` drives a source checkout (it builds into .build/), so it is not installed.
#catkin_lint: ignore uninstalled_script

# ---- benchmarks (./sarl bench) ----------------------------------------------------------------
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_nn src/bench/bench_nn.cpp)
  target_link_libraries(bench_nn sa_rl_core benchmark::benchmark)
  add_executable(bench_attacks src/bench/bench_attacks.cpp)
  target_link_libraries(bench_attacks sa_rl_core benchmark::benchmark)
  add_executable(bench_bounds src/bench/bench_bounds.cpp)
  target_link_libraries(bench_bounds sa_rl_core benchmark::benchmark)
  add_executable(bench_ddpg src/bench/bench_ddpg.cpp)
  target_link_libraries(bench_ddpg sa_rl_core benchmark::benchmark)
  add_executable(bench_ppo src/bench/bench_ppo.cpp)
  target_link_libraries(bench_ppo sa_rl_core benchmark::benchmark)
  add_executable(bench_dqn src/bench/bench_dqn.cpp)
  target_link_libraries(bench_dqn sa_rl_core benchmark::benchmark)
  add_executable(bench_envs src/bench/bench_envs.cpp)
  target_link_libraries(bench_envs sa_rl_core benchmark::benchmark)
  add_executable(bench_auth src/bench/bench_auth.cpp)
  target_link_libraries(bench_auth sa_rl_ros benchmark::benchmark)
  install(TARGETS bench_attacks bench_auth bench_bounds bench_ddpg bench_dqn bench_envs bench_nn bench_ppo
    RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

# ---- tests (./sarl test) ----------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  # A unit gtest: test/<area>/test_<name>.cpp mirrors src/<area>/<name>.cpp.
  function(sa_rl_add_gtest path)
    string(REPLACE "/" "_" target ${path})
    catkin_add_gtest(${target} test/${path}.cpp WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    target_link_libraries(${target} sa_rl_core ${GTEST_MAIN_LIBRARIES})
    target_include_directories(${target} PRIVATE test)
    target_compile_definitions(${target} PRIVATE SA_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endfunction()

  foreach(t
      algorithms/test_actor_registry
      algorithms/test_adversary_mdp
      algorithms/test_atla
      algorithms/test_checkpoint
      algorithms/test_ddpg
      algorithms/test_dqn
      algorithms/test_exploration
      algorithms/test_gae
      algorithms/test_learner_coordinator
      algorithms/test_off_policy_keys
      algorithms/test_on_policy_iteration
      attacks/test_attack
      attacks/test_ball_search
      attacks/test_paad
      algorithms/test_ppo
      algorithms/test_recurrent_ppo
      algorithms/test_prioritized_replay
      algorithms/test_rate_limiter
      algorithms/test_trainer
      algorithms/test_wocar
      algorithms/test_replay_buffer
      algorithms/test_robust_sarsa
      common/test_atomic_file
      common/test_auth
      common/test_background_writer
      common/test_cli
      common/test_config
      common/test_image
      common/test_rng
      common/test_stats
      common/test_thread_pool
      bounds/test_bounds
      bounds/test_certificates
      envs/test_minatar
      envs/test_render_planes
      envs/test_start_ordered_episodes
      envs/test_tasks
      envs/test_vector_env
      nn/test_tape
      nn/test_network
      nn/test_losses
      nn/test_distributions
      nn/test_optimizer
      nn/test_observation_filter
      nn/test_network_json
      nn/test_lstm
      nn/test_recurrent_network
      samdp/test_solver
      samdp/test_loader)
    sa_rl_add_gtest(${t})
  endforeach()
  # The golden runs' recorded hashes hold for the flags they were recorded with (Release,
  # -march=native): another optimization level contracts floating-point operations differently.
  if(CMAKE_BUILD_TYPE STREQUAL "Release" AND SA_RL_NATIVE)
    target_compile_definitions(algorithms_test_trainer PRIVATE SA_RL_GOLDEN_FLAGS=1)
  endif()

  sa_rl_add_gtest(ros/test_conversions)
  target_link_libraries(ros_test_conversions sa_rl_ros)
  sa_rl_add_gtest(ros/test_auth)
  target_link_libraries(ros_test_auth sa_rl_ros)
  sa_rl_add_gtest(ros/test_local_service)
  target_link_libraries(ros_test_local_service sa_rl_ros)
  sa_rl_add_gtest(ros/test_policy_history)
  target_link_libraries(ros_test_policy_history sa_rl_ros)
  # >= 10^6 mutated messages, files and configs of each kind through the nodes' validation.
  sa_rl_add_gtest(ros/test_fuzz)
  target_link_libraries(ros_test_fuzz sa_rl_ros)

  # Every launch file parses, with the args a user must give.
  find_package(roslaunch REQUIRED)
  foreach(f train actor adversary certifier)
    roslaunch_add_file_check(launch/${f}.launch)
  endforeach()
  roslaunch_add_file_check(launch/evaluate.launch checkpoint:=/tmp/run env:=Hopper-v3 out:=/tmp/eval)
  roslaunch_add_file_check(launch/rs_train.launch checkpoint:=/tmp/run env:=Hopper-v3
    out:=/tmp/critic.json)
  roslaunch_add_file_check(launch/multihost.launch address:=10.0.0.2 env_loader:=/opt/env.sh auth_key_file:=/tmp/graph.key)

  # Node tests: rostest starts the real nodes from test/ros/<node>.test beside the test node.
  find_package(rostest REQUIRED)
  add_rostest_gtest(ros_test_adversary_node test/ros/adversary.test test/ros/test_adversary_node.cpp)
  target_link_libraries(ros_test_adversary_node sa_rl_ros ${GTEST_LIBRARIES})
  target_include_directories(ros_test_adversary_node PRIVATE test)
  target_compile_definitions(ros_test_adversary_node PRIVATE SA_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(ros_test_adversary_node adversary_node sa_rl_nodelets)
  add_rostest(test/ros/adversary_nodelet.test DEPENDENCIES ros_test_adversary_node nodelet_manager)
  add_rostest_gtest(ros_test_train test/ros/train_one_actor.test test/ros/test_train.cpp)
  target_link_libraries(ros_test_train sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_train actor_node learner_node)
  add_rostest(test/ros/train_two_actors.test DEPENDENCIES ros_test_train)
  add_rostest(test/ros/train_many_actors.test DEPENDENCIES ros_test_train)
  add_rostest(test/ros/train_in_process.test DEPENDENCIES ros_test_train sa_rl_nodelets nodelet_manager)
  # Its master must be reachable from a network namespace: in_netns.sh binds it to the veth.
  catkin_run_tests_target("rostest" "test_ros_train_netns.test" "rostest-test_ros_train_netns.xml"
    COMMAND "bash ${PROJECT_SOURCE_DIR}/test/ros/in_netns.sh --rostest --pkgdir=${PROJECT_SOURCE_DIR} --package=${PROJECT_NAME} --results-filename test_ros_train_netns.xml --results-base-dir ${CATKIN_TEST_RESULTS_DIR} ${PROJECT_SOURCE_DIR}/test/ros/train_netns.test"
    DEPENDENCIES ros_test_train actor_node learner_node)
  add_rostest(test/ros/train_sa_ppo.test DEPENDENCIES ros_test_train)
  add_rostest(test/ros/train_wocar.test DEPENDENCIES ros_test_train)
  add_rostest(test/ros/train_lstm.test DEPENDENCIES ros_test_train)
  add_rostest(test/ros/train_slow_update.test DEPENDENCIES ros_test_train)
  add_rostest_gtest(ros_test_adversary_train test/ros/adversary_train.test test/ros/test_adversary_train.cpp)
  target_link_libraries(ros_test_adversary_train sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_adversary_train actor_node learner_node)
  add_rostest(test/ros/paad_train.test DEPENDENCIES ros_test_adversary_train)
  add_rostest_gtest(ros_test_train_atla test/ros/train_atla.test test/ros/test_train_atla.cpp)
  target_link_libraries(ros_test_train_atla sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_train_atla actor_node learner_node certifier_node)
  add_rostest(test/ros/train_pa_atla.test DEPENDENCIES ros_test_train_atla)
  add_rostest(test/ros/train_atla_lstm.test DEPENDENCIES ros_test_train_atla)
  add_rostest_gtest(ros_test_train_attacked test/ros/train_attacked.test test/ros/test_train_attacked.cpp)
  target_link_libraries(ros_test_train_attacked sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_train_attacked actor_node learner_node adversary_node certifier_node)
  add_rostest(test/ros/train_attacked_in_process.test DEPENDENCIES ros_test_train_attacked sa_rl_nodelets nodelet_manager)
  add_rostest_gtest(ros_test_train_ddpg test/ros/train_ddpg.test test/ros/test_train_ddpg.cpp)
  target_link_libraries(ros_test_train_ddpg sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_train_ddpg actor_node learner_node certifier_node)
  add_rostest(test/ros/train_sa_ddpg.test DEPENDENCIES ros_test_train_ddpg)
  add_rostest_gtest(ros_test_train_dqn test/ros/train_dqn.test test/ros/test_train_dqn.cpp)
  target_link_libraries(ros_test_train_dqn sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_train_dqn actor_node learner_node certifier_node)
  add_rostest(test/ros/train_sa_dqn.test DEPENDENCIES ros_test_train_dqn)
  add_rostest_gtest(ros_test_evaluate_dqn test/ros/evaluate_dqn.test test/ros/test_evaluate_dqn.cpp)
  target_link_libraries(ros_test_evaluate_dqn sa_rl_ros ${GTEST_LIBRARIES})
  target_compile_definitions(ros_test_evaluate_dqn PRIVATE
    RENDER_EPISODE="$<TARGET_FILE:render_episode>")
  add_dependencies(ros_test_evaluate_dqn evaluator_node actor_node adversary_node certifier_node render_episode)
  add_rostest_gtest(ros_test_evaluate test/ros/evaluate.test test/ros/test_evaluate.cpp)
  target_link_libraries(ros_test_evaluate sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_evaluate evaluator_node actor_node adversary_node certifier_node)
  # Faults: the test starts, kills and restarts the node executables itself.
  add_rostest_gtest(ros_test_faults test/ros/faults.test test/ros/test_faults.cpp)
  target_link_libraries(ros_test_faults sa_rl_ros ${GTEST_LIBRARIES})
  target_include_directories(ros_test_faults PRIVATE test)
  target_compile_definitions(ros_test_faults PRIVATE SA_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    LEARNER_NODE="$<TARGET_FILE:learner_node>" ACTOR_NODE="$<TARGET_FILE:actor_node>"
    ADVERSARY_NODE="$<TARGET_FILE:adversary_node>" CERTIFIER_NODE="$<TARGET_FILE:certifier_node>"
    EVALUATOR_NODE="$<TARGET_FILE:evaluator_node>")
  add_dependencies(ros_test_faults learner_node actor_node adversary_node certifier_node
    evaluator_node)
  # An actor host cut off and back (issue 42): two more namespaces, the master bound to host 3's.
  catkin_add_executable_with_gtest(ros_test_hosts_cut test/ros/test_hosts_cut.cpp EXCLUDE_FROM_ALL)
  target_link_libraries(ros_test_hosts_cut sa_rl_ros ${GTEST_LIBRARIES})
  target_include_directories(ros_test_hosts_cut PRIVATE test)
  target_compile_definitions(ros_test_hosts_cut PRIVATE SA_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    LEARNER_NODE="$<TARGET_FILE:learner_node>" ACTOR_NODE="$<TARGET_FILE:actor_node>")
  catkin_run_tests_target("rostest" "test_ros_hosts_cut.test" "rostest-test_ros_hosts_cut.xml"
    COMMAND "env SA_RL_NETNS_HOST=3 bash ${PROJECT_SOURCE_DIR}/test/ros/in_netns.sh --rostest --pkgdir=${PROJECT_SOURCE_DIR} --package=${PROJECT_NAME} --results-filename test_ros_hosts_cut.xml --results-base-dir ${CATKIN_TEST_RESULTS_DIR} ${PROJECT_SOURCE_DIR}/test/ros/hosts_cut.test"
    DEPENDENCIES ros_test_hosts_cut actor_node learner_node)
  add_rostest_gtest(ros_test_certifier_node test/ros/certifier.test test/ros/test_certifier_node.cpp)
  target_link_libraries(ros_test_certifier_node sa_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(ros_test_certifier_node certifier_node)

  # The command-line tools, end to end (exit codes, JSON, files): test/tools/test_<tool>.cpp
  # runs the executable whose path it gets as TOOL_PATH.
  foreach(tool samdp_solve sarl_env certify_tool rs_train state_stats render_episode)
    sa_rl_add_gtest(tools/test_${tool})
    target_compile_definitions(tools_test_${tool} PRIVATE TOOL_PATH="$<TARGET_FILE:${tool}>")
    add_dependencies(tools_test_${tool} ${tool})
  endforeach()
  # The Table 1 script on hand-made sweeps with known ratios.
  sa_rl_add_gtest(tools/test_results_table)
  target_compile_definitions(tools_test_results_table
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/results_table.py")
  # The game's eps from hand-made DQN eps sweeps with known choices.
  sa_rl_add_gtest(tools/test_choose_eps)
  target_compile_definitions(tools_test_choose_eps
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/choose_eps.py")

  sa_rl_add_gtest(tools/test_reproduce_scripts)
  # The README's first command (scripts/demo.sh) on a short setting, through the real nodes.
  sa_rl_add_gtest(tools/test_demo)
  add_dependencies(tools_test_demo learner_node actor_node certifier_node evaluator_node
    adversary_node render_episode)
  # The SA-DDPG configs from the DDPG configs and the measured state std.
  sa_rl_add_gtest(tools/test_sa_ddpg_configs)
  target_compile_definitions(tools_test_sa_ddpg_configs
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/sa_ddpg_configs.py")
  # docs/results.md's generated tables against the shipped sweeps.
  sa_rl_add_gtest(tools/test_results_doc)
  target_compile_definitions(tools_test_results_doc
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/results_doc.py")
  # The results' shipped-agents tables against the manifest, and on a hand-made one.
  sa_rl_add_gtest(tools/test_shipped_agents)
  target_compile_definitions(tools_test_shipped_agents
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/shipped_agents.py")
  # A shipped agent's re-sweep into its directory and the manifest, and what is refused.
  sa_rl_add_gtest(tools/test_ship_agent)
  target_compile_definitions(tools_test_ship_agent
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/ship_agent.py")
  # The ATLA reference's released models as checkpoints, on models written in their layout.
  sa_rl_add_gtest(tools/test_import_atla_model)
  # The scripts' private ROS masters, with stand-in rosmasters.
  sa_rl_add_gtest(tools/test_sarl_common)
  # The test run's summary on hand-made JUnit files.
  sa_rl_add_gtest(tools/test_test_summary)
  target_compile_definitions(tools_test_test_summary
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/test_summary.py")

  sa_rl_add_gtest(tools/test_train_report)
  target_compile_definitions(tools_test_train_report
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/train_report.py")
  # The learner's capacity benchmark on two actors, through the real nodes.
  sa_rl_add_gtest(tools/test_bench_capacity)
  target_compile_definitions(tools_test_bench_capacity
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/bench_capacity.py")
  add_dependencies(tools_test_bench_capacity learner_node actor_node certifier_node)
  # The attack sweep script, end to end through evaluate.launch and rs_train.
  sa_rl_add_gtest(tools/test_attack_sweep)
  target_compile_definitions(tools_test_attack_sweep
    PRIVATE TOOL_PATH="${PROJECT_SOURCE_DIR}/scripts/attack_sweep.py")
  add_dependencies(tools_test_attack_sweep rs_train evaluator_node actor_node adversary_node
    certifier_node learner_node nodelet_manager sa_rl_nodelets)
endif()
