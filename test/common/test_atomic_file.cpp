#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"

namespace sa_rl {
namespace {

namespace fs = std::filesystem;

struct ScratchDir {
  fs::path path =
      fs::temp_directory_path() / ("sa_rl_atomic_" + std::to_string(::getpid()) + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  ScratchDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() { fs::remove_all(path); }
};

void write_version(const std::string& dir, int version) {
  write_file_atomically(dir + "/a.txt", std::to_string(version));
  write_file_atomically(dir + "/b.txt", std::to_string(version));
}

TEST(ReplaceDirectoryAtomically, CreatesThenReplacesAndLeavesNoStagingBehind) {
  ScratchDir scratch;
  const std::string dir = (scratch.path / "checkpoint").string();
  replace_directory_atomically(dir, [](const std::string& s) { write_version(s, 1); });
  EXPECT_EQ(read_file(dir + "/a.txt"), "1");
  replace_directory_atomically(dir, [](const std::string& s) { write_version(s, 2); });
  EXPECT_EQ(read_file(dir + "/b.txt"), "2");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(scratch.path)) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1) << "only the checkpoint directory itself";
}

TEST(ReplaceDirectoryAtomically, KeepsWhatOthersWroteThereAndOpenFilesStayWritable) {
  ScratchDir scratch;
  const std::string dir = (scratch.path / "checkpoint").string();
  replace_directory_atomically(dir, [](const std::string& s) { write_version(s, 1); });
  // A recorder writing its bag into the checkpoint directory, and a snapshot below it.
  std::FILE* bag = std::fopen((dir + "/train.bag.active").c_str(), "w");
  ASSERT_NE(bag, nullptr);
  std::fputs("first ", bag);
  std::fflush(bag);
  fs::create_directories(dir + "/snapshots/early");
  write_file_atomically(dir + "/snapshots/early/state.json", "{}");
  replace_directory_atomically(dir, [](const std::string& s) { write_version(s, 2); });
  std::fputs("second", bag);
  std::fclose(bag);
  EXPECT_EQ(read_file(dir + "/a.txt"), "2");
  EXPECT_EQ(read_file(dir + "/train.bag.active"), "first second");
  EXPECT_EQ(read_file(dir + "/snapshots/early/state.json"), "{}");
}

TEST(ReplaceDirectoryAtomically, AFailedWriteLeavesThePreviousVersion) {
  ScratchDir scratch;
  const std::string dir = (scratch.path / "checkpoint").string();
  replace_directory_atomically(dir, [](const std::string& s) { write_version(s, 1); });
  EXPECT_THROW(replace_directory_atomically(dir,
                                            [](const std::string& s) {
                                              write_file_atomically(s + "/a.txt", "2");
                                              throw std::runtime_error("disk full");
                                            }),
               std::runtime_error);
  EXPECT_EQ(read_file(dir + "/a.txt"), "1");
  EXPECT_EQ(read_file(dir + "/b.txt"), "1");
}

TEST(PinnedDirectory, AReaderNeverMixesFilesOfTwoVersions) {
  ScratchDir scratch;
  const std::string dir = (scratch.path / "checkpoint").string();
  replace_directory_atomically(dir, [](const std::string& s) { write_version(s, 0); });
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int v = 1; v <= 300; ++v)
      replace_directory_atomically(dir, [v](const std::string& s) { write_version(s, v); });
    done = true;
  });
  long reads = 0, mixed = 0, retried = 0;
  while (!done || reads < 50) {
    const PinnedDirectory pinned(dir);
    try {
      const std::string a = read_file(pinned.path("a.txt"));
      const std::string b = read_file(pinned.path("b.txt"));
      ++reads;
      if (a != b) ++mixed;
    } catch (const InputError&) {
      // Only a directory swapped out and removed meanwhile may lose its files.
      ASSERT_TRUE(pinned.replaced());
      ++retried;
    }
  }
  writer.join();
  EXPECT_EQ(mixed, 0) << "of " << reads << " reads (" << retried << " retried)";
}

}  // namespace
}  // namespace sa_rl
