// render_episode: draws an episode from an evaluation bag.
// MinAtar: each frame shows the true state and, beside it, what the agent saw (the perturbed
// observation, with the attack's partial cell values as tints), as an animated GIF.
// MuJoCo tasks: MuJoCo's renderer draws the simulator state recorded per step (exact, not
// re-simulated) with a tracking camera and an overlay of step, return, reward and perturbation
// size, as MP4 and/or GIF; with --second-bag two episodes side by side (e.g. PPO and SA-PPO under
// the same attack). Without an X display it re-runs itself under xvfb-run.

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <optional>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/common/cli.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/image.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/envs/mujoco_env.h"
#include "sa_rl/envs/render_planes.h"
#include "sa_rl/render/mujoco_renderer.h"
#include "sa_rl/ros/conversions.h"

using namespace sa_rl;

namespace {

// The rollout `m` holds, or null for another type; InputError naming the migration for a Rollout
// of an older layout (a bag recorded before the message last changed).
Rollout::ConstPtr rollout_of(const rosbag::MessageInstance& m, const std::string& bag_path) {
  const Rollout::ConstPtr r = m.instantiate<Rollout>();
  if (!r && m.getDataType() == ros::message_traits::datatype<Rollout>()) {
    throw InputError(bag_path + ": its rollouts are of an older sa_rl/Rollout layout (md5 " +
                     m.getMD5Sum() + "; this build reads " +
                     ros::message_traits::md5sum<Rollout>() + "): migrate the bag with `rosbag fix " +
                     bag_path + " NEW.bag $(rospack find sa_rl)/migration_rules/messages.bmr`");
  }
  return r;
}

rosbag::Bag open_bag(const std::string& path) {
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw InputError("option --bag: " + path + ": " + e.what());
  }
  return bag;
}

int integer_option(const CommandLine& cli, const std::string& name, double fallback, int low,
                   int high) {
  const double v = cli.number(name, fallback);
  if (v < low || v > high || v != static_cast<int>(v))
    throw InputError("option --" + name + ": expected an integer in [" + std::to_string(low) +
                     ", " + std::to_string(high) + "]");
  return static_cast<int>(v);
}

int render_planes_episode(const CommandLine& cli) {
  const std::string bag_path = cli.required("bag"), env_name = cli.required("env"),
                    gif_path = cli.required("gif");
  const std::string png_path = cli.value("png").value_or("");
  const double episode_d = cli.number("episode", 0), cell_d = cli.number("cell", 16),
               delay_d = cli.number("delay", 10);
  if (episode_d < 0 || episode_d != static_cast<int>(episode_d))
    throw InputError("option --episode: expected an integer >= 0");
  if (cell_d < 2 || cell_d > 64 || cell_d != static_cast<int>(cell_d))
    throw InputError("option --cell: expected an integer in [2, 64]");
  if (delay_d < 1 || delay_d > 1000 || delay_d != static_cast<int>(delay_d))
    throw InputError("option --delay: expected an integer in [1, 1000]");
  const int wanted = static_cast<int>(episode_d), cell = static_cast<int>(cell_d);
  const envs::ImageShape shape = envs::make_env(env_name)->observation_shape();
  if (!shape.is_image())
    throw InputError("option --env: " + env_name + " has no image observation (MinAtar/*)");
  rosbag::Bag bag = open_bag(bag_path);
  std::unique_ptr<GifEncoder> gif;
  int episode = 0, frames = 0, attacked = 0;
  double ret = 0;
  bool done = false;
  const int size = shape.channels * shape.height * shape.width;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/rollouts"))) {
    const Rollout::ConstPtr r = rollout_of(m, bag_path);
    if (!r || done) continue;
    if (!ros_bridge::rollout_problem(*r).empty() ||
        r->observation_size != static_cast<uint32_t>(size))
      throw InputError(bag_path + ": a rollout that is not of " + env_name);
    const algorithms::StepChunk c = ros_bridge::chunk_from_msg(*r);
    for (int t = 0; t < c.steps && !done; ++t) {
      const Eigen::Index row = static_cast<Eigen::Index>(t) * c.envs;  // copy 0
      if (episode == wanted) {
        const Eigen::VectorXd truth = c.raw_observations.row(row).transpose().cast<double>();
        const Eigen::VectorXd seen = c.observations.row(row).transpose().cast<double>();
        const RgbImage frame = envs::side_by_side(envs::render_planes(truth, shape, cell),
                                                  envs::render_planes(seen, shape, cell));
        if (!gif) {
          gif = std::make_unique<GifEncoder>(frame.width, frame.height, static_cast<int>(delay_d),
                                             envs::plane_palette(shape.channels));
          if (!png_path.empty()) write_png(png_path, frame);
        }
        gif->add_frame(frame);
        ++frames;
        attacked += c.perturbed[static_cast<size_t>(row)] != 0;
        ret += c.rewards(row, 0);
      }
      if (c.terminated[static_cast<size_t>(row)] || c.truncated[static_cast<size_t>(row)]) {
        done = episode == wanted;
        ++episode;
      }
    }
  }
  if (!gif) {
    throw InputError(bag_path + ": has " + std::to_string(episode) +
                     " episodes of copy 0, no episode " + std::to_string(wanted));
  }
  gif->save(gif_path);
  std::cout << gif_path << ": episode " << wanted << ", " << frames << " frames (" << attacked
            << " attacked), return " << ret << (done ? "" : " (the bag ends before the episode)")
            << "\n";
  return 0;
}

// One step of an episode as the bag recorded it (actor copy 0).
struct RecordedStep {
  Eigen::VectorXd state;
  double reward = 0;
  bool attacked = false;
  double perturbation = 0;  // l-inf change of the normalized observation the policy saw
};

struct RecordedEpisode {
  std::vector<RecordedStep> steps;
  bool complete = false;  // the bag holds the episode's last step
  int episodes_in_bag = 0;
};

RecordedEpisode read_mujoco_episode(const std::string& bag_path, const std::string& env_name,
                                    int wanted) {
  rosbag::Bag bag = open_bag(bag_path);
  const std::unique_ptr<envs::Env> env = envs::make_env(env_name);
  std::optional<nn::ObservationFilter> filter;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/policy"))) {
    if (const PolicyParams::ConstPtr p = m.instantiate<PolicyParams>()) {
      filter = ros_bridge::snapshot_from_msg(*p).policy.observation_filter;
      break;
    }
  }
  RecordedEpisode out;
  int episode = 0;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/rollouts"))) {
    const Rollout::ConstPtr r = rollout_of(m, bag_path);
    if (!r || out.complete) continue;
    if (!ros_bridge::rollout_problem(*r).empty() ||
        r->observation_size != static_cast<uint32_t>(env->observation_size()))
      throw InputError(bag_path + ": a rollout that is not of " + env_name);
    if (r->simulator_state_size != static_cast<uint32_t>(env->simulator_state_size()))
      throw InputError(bag_path +
                       ": the rollouts carry no simulator states (recorded before "
                       "evaluate.launch bag:=... recorded them?)");
    const algorithms::StepChunk c = ros_bridge::chunk_from_msg(*r);
    for (int t = 0; t < c.steps && !out.complete; ++t) {
      const Eigen::Index row = static_cast<Eigen::Index>(t) * c.envs;  // copy 0
      if (episode == wanted) {
        RecordedStep step;
        step.state = c.simulator_states.row(row).transpose();
        step.reward = c.rewards(row, 0);
        step.attacked = c.perturbed[static_cast<size_t>(row)] != 0;
        nn::Matrix clean = c.raw_observations.row(row);
        if (filter) clean = filter->normalize(clean);
        step.perturbation = (c.observations.row(row) - clean).cwiseAbs().maxCoeff();
        out.steps.push_back(std::move(step));
      }
      if (c.terminated[static_cast<size_t>(row)] || c.truncated[static_cast<size_t>(row)]) {
        out.complete = episode == wanted;
        ++episode;
      }
    }
  }
  out.episodes_in_bag = episode;
  if (out.steps.empty()) {
    throw InputError(bag_path + ": has " + std::to_string(episode) +
                     " episodes of copy 0, no episode " + std::to_string(wanted));
  }
  return out;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

int render_mujoco_episodes(const CommandLine& cli) {
  const std::string env_name = cli.required("env");
  const std::string mp4 = cli.value("mp4").value_or(""), gif = cli.value("gif").value_or(""),
                    png = cli.value("png").value_or("");
  if (mp4.empty() && gif.empty() && png.empty())
    throw InputError("options --mp4, --gif, --png: give at least one output");
  const int wanted = integer_option(cli, "episode", 0, 0, 1 << 30);
  const int width = integer_option(cli, "width", 480, 16, 2048) / 2 * 2;
  const int height = integer_option(cli, "height", 360, 16, 2048) / 2 * 2;
  const int every = integer_option(cli, "every", 2, 1, 100);
  std::vector<std::string> bags{cli.required("bag")};
  std::vector<std::string> titles{cli.value("title").value_or("")};
  if (const auto second = cli.value("second-bag")) {
    bags.push_back(*second);
    titles.push_back(cli.value("second-title").value_or(""));
  }
  std::vector<RecordedEpisode> episodes;
  for (const std::string& b : bags) episodes.push_back(read_mujoco_episode(b, env_name, wanted));

  render::MujocoRenderer renderer(env_name, width, height);
  const std::unique_ptr<envs::Env> env = envs::make_env(env_name);
  const double dt = dynamic_cast<const envs::MujocoEnv&>(*env).dt();
  size_t longest = 0;
  for (const RecordedEpisode& e : episodes) longest = std::max(longest, e.steps.size());
  const int gap = episodes.size() > 1 ? 8 : 0;
  const int frame_width = static_cast<int>(episodes.size()) * width + gap;
  const double fps = std::min(60.0, 1.0 / (dt * every));
  std::unique_ptr<render::VideoWriter> video;
  if (!mp4.empty() || !gif.empty())
    video = std::make_unique<render::VideoWriter>(mp4, gif, frame_width, height, fps,
                                                  std::min(frame_width, 640) / 2 * 2);
  // The still: 60 steps in (the start is a standing pose); side by side, 20 steps after the
  // shorter episode ended, so that one is seen over and the other going on.
  size_t shortest = longest;
  for (const RecordedEpisode& e : episodes) shortest = std::min(shortest, e.steps.size());
  const size_t still_step =
      std::min(longest - 1, episodes.size() > 1 && shortest < longest ? shortest + 19 : 60);
  std::vector<double> returns(episodes.size(), 0.0);
  std::vector<int> attacked(episodes.size(), 0);
  long frames = 0;
  for (size_t t = 0; t < longest; ++t) {
    for (size_t k = 0; k < episodes.size(); ++k) {
      if (t < episodes[k].steps.size()) {
        returns[k] += episodes[k].steps[t].reward;
        attacked[k] += episodes[k].steps[t].attacked;
      }
    }
    const bool last = t + 1 == longest;
    if (t % static_cast<size_t>(every) != 0 && !last && t != still_step) continue;
    RgbImage frame(frame_width, height, RgbColor{255, 255, 255});
    for (size_t k = 0; k < episodes.size(); ++k) {
      const RecordedEpisode& e = episodes[k];
      const size_t i = std::min(t, e.steps.size() - 1);
      const RecordedStep& step = e.steps[i];
      render::Overlay overlay;
      overlay.title = titles[k];
      const bool over = t >= e.steps.size() - 1 && e.complete;
      overlay.lines = {
          {"step", std::to_string(i + 1) + (over ? " (episode over)" : "")},
          {"return", fixed(returns[k], 1)},
          {"reward", fixed(step.reward, 2)},
          {"attacked", step.attacked ? "yes, |d obs|inf " + fixed(step.perturbation, 3) : "no"}};
      frame.paste(renderer.draw(step.state, overlay), static_cast<int>(k) * (width + gap), 0);
    }
    if (t == still_step && !png.empty()) write_png(png, frame);
    if (t % static_cast<size_t>(every) != 0 && !last) continue;  // the still only
    if (video) video->add(frame);
    ++frames;
  }
  if (video) video->finish();
  for (size_t k = 0; k < episodes.size(); ++k) {
    std::cout << bags[k] << ": episode " << wanted << ", " << episodes[k].steps.size() << " steps ("
              << attacked[k] << " attacked), return " << fixed(returns[k], 1)
              << (episodes[k].complete ? "" : " (the bag ends before the episode)") << "\n";
  }
  for (const std::string& out : {mp4, gif, png})
    if (!out.empty()) std::cout << "wrote " << out << "\n";
  std::cout << frames << " frames of " << frame_width << "x" << height << " at " << fixed(fps, 1)
            << " fps (every " << every << " steps)\n";
  return 0;
}

int run(int argc, char** argv) {
  CommandLine cli(
      "render_episode",
      "Draws an episode from an evaluation bag. MinAtar: the true state beside the agent's "
      "(perturbed) view, as a GIF. MuJoCo tasks: MuJoCo's renderer on the recorded simulator "
      "states, as MP4/GIF/PNG, optionally two bags side by side.",
      {{"bag", "PATH", "an evaluation bag (evaluate.launch bag:=...) (required)"},
       {"env", "NAME", "the task of the bag, e.g. Hopper-v3 or MinAtar/Breakout-v1 (required)"},
       {"gif", "PATH", "the animation to write (MinAtar: required)"},
       {"mp4", "PATH", "MuJoCo tasks: an H.264 video to write"},
       {"png", "PATH", "also write one frame as a PNG (MinAtar: the first)"},
       {"episode", "K", "the episode to draw, counted from 0 in actor copy 0 (default 0)"},
       {"second-bag", "PATH", "MuJoCo tasks: a second bag of the same task, drawn on the right"},
       {"title", "TEXT", "MuJoCo tasks: the caption of the (left) episode"},
       {"second-title", "TEXT", "MuJoCo tasks: the caption of the right episode"},
       {"width", "PX", "MuJoCo tasks: width of one episode's picture (default 480)"},
       {"height", "PX", "MuJoCo tasks: height (default 360)"},
       {"every", "K", "MuJoCo tasks: draw every K-th step (default 2; fps follows)"},
       {"cell", "PX", "MinAtar: pixels per cell (default 16)"},
       {"delay", "CS", "MinAtar: hundredths of a second per frame (default 10)"}});
  if (!cli.parse(argc, argv)) return 0;
  const std::string env_name = cli.required("env");
  if (envs::make_env(env_name)->observation_shape().is_image()) return render_planes_episode(cli);
  // MuJoCo's renderer needs an X display; without one, run again under a virtual one.
  const char* display = std::getenv("DISPLAY");
  if ((display == nullptr || *display == '\0') && std::getenv("SA_RL_UNDER_XVFB") == nullptr) {
    setenv("SA_RL_UNDER_XVFB", "1", 1);
    std::vector<char*> args{const_cast<char*>("xvfb-run"), const_cast<char*>("-a"),
                            const_cast<char*>("-s"), const_cast<char*>("-screen 0 640x480x24")};
    std::string self = "/proc/self/exe";
    char path[4096];
    const ssize_t n = readlink("/proc/self/exe", path, sizeof(path) - 1);
    if (n > 0) self.assign(path, static_cast<size_t>(n));
    args.push_back(self.data());
    for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    execvp("xvfb-run", args.data());
    throw InputError("no X display and xvfb-run is missing (Debian package xvfb): cannot render " +
                     env_name);
  }
  return render_mujoco_episodes(cli);
}

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("render_episode", [&] { return run(argc, argv); });
}
