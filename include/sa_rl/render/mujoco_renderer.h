#pragma once

// Pictures of MuJoCo tasks drawn by MuJoCo's own renderer in an offscreen OpenGL context (a
// hidden GLFW window; on a headless machine under Xvfb: `xvfb-run -a`). The task's model gets a
// checkered floor, a sky and a light for the picture only: the states drawn are set, not
// simulated, so the physics is untouched. Kept out of sa_rl_core, which needs no GL.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "sa_rl/common/image.h"

namespace sa_rl::render {

struct CameraOptions {
  double distance = 0;  // 0: from the model's extent
  double azimuth = 90;  // degrees: 90 looks at the x-z plane the planar walkers move in
  double elevation = -8;
};

// Lines of text drawn over the top-left corner: labels on the left, their values beside them.
struct Overlay {
  std::string title;  // top right, e.g. "PPO under MAD (eps 0.075)"
  std::vector<std::pair<std::string, std::string>> lines;
};

class MujocoRenderer {
 public:
  // Throws InputError for a task that is not a MuJoCo one and when no GL context can be made
  // (no X display: the message says to run under xvfb-run).
  MujocoRenderer(const std::string& env_name, int width, int height, CameraOptions camera = {});
  ~MujocoRenderer();
  MujocoRenderer(const MujocoRenderer&) = delete;
  MujocoRenderer& operator=(const MujocoRenderer&) = delete;

  int simulator_state_size() const;
  // One frame of the state (qpos then qvel, as Env::simulator_state gives it), top row first.
  RgbImage draw(const Eigen::VectorXd& simulator_state, const Overlay& overlay);

 private:
  struct Gl;
  std::unique_ptr<Gl> gl_;
};

// Writes frames (all of one size, even width and height) as an H.264 MP4 and/or a GIF (ffmpeg's
// palette per file) at `fps`; empty paths are skipped. Throws InputError if ffmpeg is missing or
// fails, naming its output.
class VideoWriter {
 public:
  VideoWriter(std::string mp4_path, std::string gif_path, int width, int height, double fps,
              int gif_width = 0);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;
  void add(const RgbImage& frame);
  // Waits for ffmpeg; throws if it failed. The files appear complete or not at all.
  void finish();

 private:
  std::string mp4_, gif_, raw_path_;
  int width_, height_, gif_width_;
  double fps_;
  FILE* raw_ = nullptr;
  long frames_ = 0;
};

}  // namespace sa_rl::render
