// render_episode on MuJoCo tasks, end to end: MuJoCo's renderer under a virtual X server (the
// tool starts xvfb-run itself when there is no display) drawing the committed bag
// test/fixtures/hopper_ppo_mad.bag. That bag is one episode of the shipped PPO Hopper agent under
// MAD: `roslaunch sa_rl evaluate.launch checkpoint:=models/agents/ppo_hopper_seed2 env:=Hopper-v3
// attack:=mad eps:=0.075 episodes:=1 envs:=1 bag:=...` (return 1179.4, 331 steps, every one
// attacked; re-recorded when the messages gained their auth field, and again when Rollout gained
// the recurrent states).

#include <gtest/gtest.h>

#include <cstdlib>
#include <set>

#include "sa_rl/common/image.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

const std::string kBag = std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/hopper_ppo_mad.bag";

test::ToolResult render(const std::string& args) {
  return test::run_tool(std::string(TOOL_PATH) + " --bag " + kBag + " --env Hopper-v3 " + args, "");
}

struct Looks {
  size_t colours = 0;
  long body = 0;  // pixels of the bodies' warm orange
  long text = 0;  // near-white overlay text
};

Looks look_at(const RgbImage& image, int x0, int x1) {
  Looks l;
  std::set<int> colours;
  for (int y = 0; y < image.height; ++y) {
    for (int x = x0; x < x1; ++x) {
      const RgbColor c = image.at(x, y);
      colours.insert(c.r << 16 | c.g << 8 | c.b);
      l.body += c.r > 150 && c.r > c.g + 40 && c.g > c.b + 20;
      l.text += c.r > 225 && c.g > 225 && c.b > 225;
    }
  }
  l.colours = colours.size();
  return l;
}

class RenderEpisode : public ::testing::Test {
 protected:
  void SetUp() override { unsetenv("DISPLAY"); }  // the tool must find its own display
  test::ScratchDir dir_{"render_episode"};
};

TEST_F(RenderEpisode, DrawsTheRecordedHopperWithFloorBodyAndOverlay) {
  std::filesystem::create_directories(dir_.path());
  const std::string png = (dir_.path() / "frame.png").string(),
                    mp4 = (dir_.path() / "episode.mp4").string(),
                    gif = (dir_.path() / "episode.gif").string();
  const test::ToolResult r = render("--png " + png + " --mp4 " + mp4 + " --gif " + gif +
                                    " --every 40 --width 320 --height 240 --title PPO");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("attacked"), std::string::npos) << r.out;
  const RgbImage image = read_png(png);
  ASSERT_EQ(image.width, 320);
  ASSERT_EQ(image.height, 240);
  const Looks l = look_at(image, 0, image.width);
  EXPECT_GT(l.colours, 100u) << "a blank or flat frame";
  EXPECT_GT(l.body, 150) << "the hopper is not in the picture";
  EXPECT_GT(l.text, 100) << "no overlay";
  // Every drawn step (every 40th plus the last) is a frame of the video.
  const test::ToolResult frames = test::run_tool(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=nb_read_frames -of csv=p=0 " +
          mp4,
      "");
  ASSERT_EQ(frames.exit_code, 0) << frames.out;
  const int steps = std::atoi(r.out.substr(r.out.find("episode 0, ") + 11).c_str());
  ASSERT_GT(steps, 100) << r.out;
  EXPECT_EQ(std::atoi(frames.out.c_str()), (steps - 1) / 40 + 1 + ((steps - 1) % 40 != 0)) << r.out;
  EXPECT_TRUE(std::filesystem::file_size(gif) > 1000);
}

TEST_F(RenderEpisode, TwoBagsSideBySideAndClearErrors) {
  std::filesystem::create_directories(dir_.path());
  const std::string png = (dir_.path() / "pair.png").string();
  test::ToolResult r =
      render("--second-bag " + kBag + " --png " + png + " --width 240 --height 180");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const RgbImage image = read_png(png);
  ASSERT_EQ(image.width, 2 * 240 + 8);
  // The same episode on both sides, without captions: identical halves.
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < 240; ++x) ASSERT_EQ(image.at(x, y), image.at(x + 248, y)) << x << "," << y;
  EXPECT_GT(look_at(image, 0, 240).body, 50);

  r = render("--png " + png + " --episode 5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("no episode 5"), std::string::npos) << r.out;
  r = test::run_tool(std::string(TOOL_PATH) + " --bag " + kBag + " --env Walker2d-v3 --png " + png,
                     "");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("not of Walker2d-v3"), std::string::npos) << r.out;
  r = render("");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("give at least one output"), std::string::npos) << r.out;
}

// A bag of the Rollout layout before recurrent policies (the fixture as first recorded) is refused
// with the migration to run; migrated by `rosbag fix` with the package's rule file, it gives the
// fixture's episode (the re-recorded bag's: 331 steps, all attacked, return 1179.4).
TEST_F(RenderEpisode, AnOlderLayoutBagIsRefusedWithItsMigrationAndDrawsOnceMigrated) {
  std::filesystem::create_directories(dir_.path());
  const std::string old_bag = test::fixture("hopper_ppo_mad_before_lstm.bag"),
                    fixed = dir_.file("fixed.bag"), png = dir_.file("frame.png");
  const std::string frame = " --env Hopper-v3 --width 64 --height 48 --png " + png;
  test::ToolResult r = test::run_tool(TOOL_PATH, "--bag " + old_bag + frame);
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("older sa_rl/Rollout layout"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("migration_rules/messages.bmr"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(png));

  r = test::run_tool("rosbag", "fix " + old_bag + " " + fixed + " " +
                                   std::string(SA_RL_SOURCE_DIR) + "/migration_rules/messages.bmr");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = test::run_tool(TOOL_PATH, "--bag " + fixed + frame);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("episode 0, 331 steps (331 attacked), return 1179.4"), std::string::npos)
      << r.out;
  EXPECT_TRUE(std::filesystem::exists(png));
}

}  // namespace
}  // namespace sa_rl
