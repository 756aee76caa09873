#include <gtest/gtest.h>

#include "input_error.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"

namespace sa_rl {
namespace {

using test::input_error_of;
std::string error_of(const std::function<void()>& f) { return input_error_of(f); }

TEST(Config, ErrorsNameFileAndKeyPath) {
  const ConfigNode root =
      ConfigNode::from_string("a: {b: [1, 2, x]}\nflag: maybe\nname: [1]\n", "cfg.yaml");
  EXPECT_EQ(root["a"]["b"][1].as_int(), 2);
  EXPECT_EQ(error_of([&] { root["a"]["b"][2].as_double(); }),
            "cfg.yaml: a.b[2]: expected a number, got \"x\"");
  EXPECT_EQ(error_of([&] { root["a"]["c"]; }), "cfg.yaml: a.c: missing key");
  EXPECT_EQ(error_of([&] { root["flag"].as_bool(); }),
            "cfg.yaml: flag: expected true or false, got \"maybe\"");
  EXPECT_EQ(error_of([&] { root["name"].as_string(); }),
            "cfg.yaml: name: expected a string, got a list");
  EXPECT_EQ(error_of([&] { root["a"].as_sequence(); }), "cfg.yaml: a: expected a list, got a map");
  EXPECT_EQ(root.keys(), (std::vector<std::string>{"a", "flag", "name"}));
}

TEST(Config, ParseErrorsNameTheLine) {
  EXPECT_NE(error_of([] {
              ConfigNode::from_string("a: [1, 2\nb: 3\n", "bad.yaml");
            }).find("bad.yaml: not valid YAML"),
            std::string::npos);
  EXPECT_EQ(error_of([] { ConfigNode::load_file("/nonexistent.yaml"); }),
            "/nonexistent.yaml: cannot open file");
}

}  // namespace
}  // namespace sa_rl
