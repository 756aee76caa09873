// render_episode: draws episodes of an image task (MinAtar) from an evaluation bag: each frame
// shows the true state and, beside it, what the agent saw (the perturbed observation, with the
// attack's partial cell values as tints), as an animated GIF, and the first frame as a PNG.

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <iostream>

#include "sa_rl/Rollout.h"
#include "sa_rl/common/cli.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/image.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/envs/render_planes.h"
#include "sa_rl/ros/conversions.h"

using namespace sa_rl;

namespace {

int run(int argc, char** argv) {
  CommandLine cli(
      "render_episode",
      "Draws episodes of an image task (MinAtar) from an evaluation bag: the true state "
      "beside the agent's (perturbed) view, as a GIF.",
      {{"bag", "PATH", "an evaluation bag (evaluate.launch bag:=...) (required)"},
       {"env", "NAME", "the task of the bag, e.g. MinAtar/Breakout-v1 (required)"},
       {"gif", "PATH", "the animation to write (required)"},
       {"png", "PATH", "also write the first frame as a PNG"},
       {"episode", "K", "the episode to draw, counted from 0 in actor copy 0 (default 0)"},
       {"cell", "PX", "pixels per cell (default 16)"},
       {"delay", "CS", "hundredths of a second per frame (default 10)"}});
  if (!cli.parse(argc, argv)) return 0;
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
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw InputError("option --bag: " + bag_path + ": " + e.what());
  }
  std::unique_ptr<GifEncoder> gif;
  int episode = 0, frames = 0, attacked = 0;
  double ret = 0;
  bool done = false;
  const int size = shape.channels * shape.height * shape.width;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/rollouts"))) {
    const Rollout::ConstPtr r = m.instantiate<Rollout>();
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

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("render_episode", [&] { return run(argc, argv); });
}
