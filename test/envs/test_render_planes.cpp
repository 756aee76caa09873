#include <gtest/gtest.h>

#include <set>

#include "sa_rl/envs/minatar.h"
#include "sa_rl/envs/render_planes.h"

namespace sa_rl::envs {
namespace {

TEST(RenderPlanes, HighestSetChannelWinsAndPartialValuesTint) {
  const ImageShape shape{3, 2, 2};
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(12);
  obs(0 * 4 + 0) = 1;  // cell (0,0): channel 0
  obs(0 * 4 + 1) = 1;  // cell (0,1): channels 0 and 2 -> 2
  obs(2 * 4 + 1) = 1;
  obs(1 * 4 + 2) = 0.5;  // cell (1,0): half of channel 1
  const RgbImage image = render_planes(obs, shape, 4);
  EXPECT_EQ(image.width, 9);
  EXPECT_EQ(image.height, 9);
  const std::vector<RgbColor> palette = plane_palette(3);
  const auto center = [&](int y, int x) { return image.at(x * 4 + 2, y * 4 + 2); };
  EXPECT_EQ(center(0, 0), palette[2]);
  EXPECT_EQ(center(0, 1), palette[4]);
  EXPECT_EQ(center(1, 1), palette[0]);    // background
  EXPECT_EQ(image.at(0, 0), palette[1]);  // grid line
  const RgbColor half = center(1, 0);
  EXPECT_NE(half, palette[0]);
  EXPECT_NE(half, palette[3]);
  EXPECT_NEAR(half.g, (palette[0].g + palette[3].g) / 2.0, 1.0);
  EXPECT_THROW(render_planes(Eigen::VectorXd::Zero(11), shape, 4), std::invalid_argument);
  EXPECT_THROW(render_planes(obs, ImageShape{}, 4), std::invalid_argument);
}

TEST(RenderPlanes, EveryGameFrameShowsItsObjects) {
  for (const std::string& game : minatar::game_names()) {
    std::unique_ptr<Env> env = make_env("MinAtar/" + game + "-v0");
    const RgbImage image = render_planes(env->reset(3), env->observation_shape(), 12);
    std::set<std::tuple<int, int, int>> colors;
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width; ++x) {
        const RgbColor c = image.at(x, y);
        colors.insert({c.r, c.g, c.b});
      }
    }
    // Background, grid and at least one object colour (Seaquest: sub and gauges).
    EXPECT_GE(colors.size(), 3u) << game;
  }
  const RgbImage a(10, 6), b(4, 8);
  const RgbImage both = side_by_side(a, b, 3);
  EXPECT_EQ(both.width, 17);
  EXPECT_EQ(both.height, 8);
}

}  // namespace
}  // namespace sa_rl::envs
