#include "sa_rl/render/mujoco_renderer.h"

#include <GLFW/glfw3.h>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sa_rl/common/error.h"
#include "sa_rl/envs/mujoco_env.h"

namespace sa_rl::render {
namespace {

// The picture-only additions to a task's MJCF: sky, checkered floor (so that motion shows),
// light, and an offscreen buffer of the frame's size.
std::string decorated_model(const std::string& xml, int width, int height) {
  const size_t open = xml.find("<mujoco");
  const size_t open_end = open == std::string::npos ? open : xml.find('>', open);
  if (open_end == std::string::npos) throw InputError("model: no <mujoco> element");
  std::ostringstream extra;
  extra << "\n<visual><global offwidth=\"" << width << "\" offheight=\"" << height
        << "\"/><quality shadowsize=\"0\"/>"
        << "<headlight ambient=\"0.35 0.35 0.35\" diffuse=\"0.55 0.55 0.55\"/></visual>\n"
        << "<asset>"
        << "<texture name=\"sarl_sky\" type=\"skybox\" builtin=\"gradient\" rgb1=\"0.62 0.75 "
           "0.88\" rgb2=\"0.16 0.2 0.28\" width=\"128\" height=\"128\"/>"
        << "<texture name=\"sarl_grid\" type=\"2d\" builtin=\"checker\" rgb1=\"0.36 0.4 0.46\" "
           "rgb2=\"0.24 0.27 0.32\" width=\"256\" height=\"256\" mark=\"edge\" markrgb=\"0.75 "
           "0.75 0.75\"/>"
        << "<material name=\"sarl_floor\" texture=\"sarl_grid\" texrepeat=\"1 1\" "
           "texuniform=\"true\" reflectance=\"0\"/>"
        << "</asset>\n";
  std::string out = xml.substr(0, open_end + 1) + extra.str() + xml.substr(open_end + 1);
  const std::string floor = "name=\"floor\"";
  const size_t f = out.find(floor);
  if (f != std::string::npos) out.insert(f + floor.size(), " material=\"sarl_floor\"");
  const std::string world = "<worldbody>";
  const size_t w = out.find(world);
  if (w == std::string::npos) throw InputError("model: no <worldbody>");
  out.insert(w + world.size(),
             "\n<light directional=\"true\" pos=\"0 0 4\" dir=\"0.2 0.3 -1\" diffuse=\"0.5 0.5 "
             "0.5\" castshadow=\"false\"/>");
  return out;
}

}  // namespace

struct MujocoRenderer::Gl {
  GLFWwindow* window = nullptr;
  mjModel* model = nullptr;
  mjData* data = nullptr;
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  int width = 0, height = 0, followed_body = 0;
  double look_height = 0;
  bool scene_made = false, context_made = false;

  ~Gl() {
    if (context_made) mjr_freeContext(&context);
    if (scene_made) mjv_freeScene(&scene);
    if (data != nullptr) mj_deleteData(data);
    if (model != nullptr) mj_deleteModel(model);
    if (window != nullptr) glfwDestroyWindow(window);
  }
};

MujocoRenderer::MujocoRenderer(const std::string& env_name, int width, int height,
                               CameraOptions camera)
    : gl_(std::make_unique<Gl>()) {
  if (width < 16 || height < 16 || width > 4096 || height > 4096)
    throw InputError("renderer: frame size must be in [16, 4096] pixels");
  const std::unique_ptr<envs::Env> env = envs::make_env(env_name);
  const auto* task = dynamic_cast<const envs::MujocoEnv*>(env.get());
  if (task == nullptr) throw InputError("renderer: " + env_name + " is not a MuJoCo task");
  const std::string path = envs::model_path({}, task->spec().model_file);
  std::ifstream in(path);
  if (!in) throw InputError("renderer: cannot read " + path);
  std::stringstream text;
  text << in.rdbuf();
  // mj_loadXML reads files: the decorated copy goes to a private temporary file.
  char tmp[] = "/tmp/sa_rl_render_XXXXXX.xml";
  const int fd = mkstemps(tmp, 4);
  if (fd < 0) throw InputError("renderer: cannot create a temporary model file");
  const std::string decorated = decorated_model(text.str(), width, height);
  const bool written =
      write(fd, decorated.data(), decorated.size()) == static_cast<ssize_t>(decorated.size());
  close(fd);
  char error[1000] = "";
  gl_->model = written ? mj_loadXML(tmp, nullptr, error, sizeof(error)) : nullptr;
  std::remove(tmp);
  if (gl_->model == nullptr)
    throw InputError("renderer: cannot load the decorated " + path + ": " + error);
  if (gl_->model->nq != task->model()->nq || gl_->model->nv != task->model()->nv)
    throw InputError("renderer: the decorated model's state differs from " + env_name + "'s");
  gl_->data = mj_makeData(gl_->model);
  // Bodies in one warm colour: the default grey vanishes against the floor.
  for (int g = 0; g < gl_->model->ngeom; ++g) {
    if (gl_->model->geom_bodyid[g] == 0) continue;
    float* rgba = gl_->model->geom_rgba + 4 * g;
    rgba[0] = 0.86f, rgba[1] = 0.56f, rgba[2] = 0.27f, rgba[3] = 1.0f;
  }

  if (glfwInit() != GLFW_TRUE) {
    throw InputError(
        "renderer: no OpenGL context (GLFW could not start: no X display?); run under "
        "`xvfb-run -a` (Debian packages xvfb, libgl1-mesa-dri)");
  }
  glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
  glfwWindowHint(GLFW_DOUBLEBUFFER, GLFW_FALSE);
  gl_->window = glfwCreateWindow(64, 64, "sa_rl", nullptr, nullptr);
  if (gl_->window == nullptr) throw InputError("renderer: GLFW could not create a GL context");
  glfwMakeContextCurrent(gl_->window);
  gl_->width = width;
  gl_->height = height;
  mjv_defaultScene(&gl_->scene);
  mjv_makeScene(gl_->model, &gl_->scene, 2000);
  gl_->scene_made = true;
  mjv_defaultOption(&gl_->option);
  mjr_defaultContext(&gl_->context);
  mjr_makeContext(gl_->model, &gl_->context, mjFONTSCALE_100);
  gl_->context_made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &gl_->context);
  if (gl_->context.currentBuffer != mjFB_OFFSCREEN)
    throw InputError("renderer: no offscreen framebuffer in this GL context");
  // A free camera that follows the first body in x and y at a fixed height, set per frame: MuJoCo's
  // tracking camera smooths its motion, so a frame would depend on the frames drawn before it.
  mjv_defaultCamera(&gl_->camera);
  gl_->camera.type = mjCAMERA_FREE;
  mj_forward(gl_->model, gl_->data);
  gl_->followed_body = gl_->model->nbody > 1 ? 1 : 0;
  gl_->look_height = 0.8 * gl_->data->xpos[3 * gl_->followed_body + 2];
  gl_->camera.distance =
      camera.distance > 0 ? camera.distance : 1.1 * std::max(1.0, gl_->model->stat.extent);
  gl_->camera.azimuth = camera.azimuth;
  gl_->camera.elevation = camera.elevation;
}

MujocoRenderer::~MujocoRenderer() = default;

int MujocoRenderer::simulator_state_size() const { return gl_->model->nq + gl_->model->nv; }

RgbImage MujocoRenderer::draw(const Eigen::VectorXd& state, const Overlay& overlay) {
  mjModel* m = gl_->model;
  mjData* d = gl_->data;
  if (state.size() != m->nq + m->nv)
    throw InputError("renderer: a simulator state of " + std::to_string(state.size()) +
                     " values, expected nq + nv = " + std::to_string(m->nq + m->nv));
  for (int i = 0; i < m->nq; ++i) d->qpos[i] = state(i);
  for (int i = 0; i < m->nv; ++i) d->qvel[i] = state(m->nq + i);
  mj_forward(m, d);
  gl_->camera.lookat[0] = d->xpos[3 * gl_->followed_body];
  gl_->camera.lookat[1] = d->xpos[3 * gl_->followed_body + 1];
  gl_->camera.lookat[2] = gl_->look_height;
  glfwMakeContextCurrent(gl_->window);
  mjv_updateScene(m, d, &gl_->option, nullptr, &gl_->camera, mjCAT_ALL, &gl_->scene);
  const mjrRect viewport{0, 0, gl_->width, gl_->height};
  mjr_render(viewport, &gl_->scene, &gl_->context);
  std::string labels, values;
  for (const auto& [label, value] : overlay.lines) {
    labels += (labels.empty() ? "" : "\n") + label;
    values += (values.empty() ? "" : "\n") + value;
  }
  if (!labels.empty())
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, labels.c_str(), values.c_str(),
                &gl_->context);
  if (!overlay.title.empty())
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPRIGHT, viewport, overlay.title.c_str(), nullptr,
                &gl_->context);
  std::vector<unsigned char> bottom_up(static_cast<size_t>(3) * gl_->width * gl_->height);
  mjr_readPixels(bottom_up.data(), nullptr, viewport, &gl_->context);
  RgbImage image(gl_->width, gl_->height);
  const size_t row = static_cast<size_t>(3) * gl_->width;
  for (int y = 0; y < gl_->height; ++y)
    std::copy_n(bottom_up.data() + row * (gl_->height - 1 - y), row, image.pixels.data() + row * y);
  return image;
}

VideoWriter::VideoWriter(std::string mp4_path, std::string gif_path, int width, int height,
                         double fps, int gif_width)
    : mp4_(std::move(mp4_path)),
      gif_(std::move(gif_path)),
      width_(width),
      height_(height),
      gif_width_(gif_width > 0 ? gif_width : width),
      fps_(fps) {
  if (mp4_.empty() && gif_.empty()) throw InputError("video: neither an MP4 nor a GIF path");
  if (width % 2 != 0 || height % 2 != 0 || width <= 0 || height <= 0)
    throw InputError("video: width and height must be positive and even (H.264)");
  if (!(fps > 0 && fps <= 240)) throw InputError("video: fps must be in (0, 240]");
  // Frames go to ffmpeg through a pipe; its outputs are written beside the targets and renamed
  // once it succeeded.
  std::ostringstream cmd;
  cmd << "ffmpeg -hide_banner -loglevel error -y -f rawvideo -pixel_format rgb24 -video_size "
      << width << "x" << height << " -framerate " << fps << " -i -";
  auto quoted = [](const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  };
  if (!mp4_.empty())
    cmd << " -c:v libx264 -pix_fmt yuv420p -crf 23 -movflags +faststart -f mp4 "
        << quoted(mp4_ + ".partial");
  if (!gif_.empty())
    cmd << " -vf 'scale=" << gif_width_
        << ":-2:flags=lanczos,split[a][b];[a]palettegen=max_colors=128[p];[b][p]paletteuse="
           "dither=bayer' -f gif "
        << quoted(gif_ + ".partial");
  raw_ = popen(cmd.str().c_str(), "w");
  if (raw_ == nullptr) throw InputError("video: cannot start ffmpeg (Debian package ffmpeg)");
}

VideoWriter::~VideoWriter() {
  if (raw_ != nullptr) {
    pclose(raw_);
    if (!mp4_.empty()) std::remove((mp4_ + ".partial").c_str());
    if (!gif_.empty()) std::remove((gif_ + ".partial").c_str());
  }
}

void VideoWriter::add(const RgbImage& frame) {
  if (frame.width != width_ || frame.height != height_)
    throw InputError("video: a frame of another size");
  if (std::fwrite(frame.pixels.data(), 1, frame.pixels.size(), raw_) != frame.pixels.size())
    throw InputError("video: ffmpeg stopped reading frames");
  ++frames_;
}

void VideoWriter::finish() {
  const int status = pclose(raw_);
  raw_ = nullptr;
  const bool ok = status == 0 && frames_ > 0;
  for (const std::string& path : {mp4_, gif_}) {
    if (path.empty()) continue;
    const std::string partial = path + ".partial";
    if (!ok) {
      std::remove(partial.c_str());
      continue;
    }
    std::error_code ec;
    std::filesystem::rename(partial, path, ec);
    if (ec) throw InputError("video: cannot rename " + partial + ": " + ec.message());
  }
  if (!ok)
    throw InputError("video: ffmpeg failed (exit status " + std::to_string(status) + ", " +
                     std::to_string(frames_) + " frames) writing " + (mp4_.empty() ? gif_ : mp4_));
}

}  // namespace sa_rl::render
