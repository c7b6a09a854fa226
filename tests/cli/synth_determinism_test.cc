// Same seed, same bytes, whatever the thread count: every file of a synth
// corpus, truth.h5 included (the time pinned with SOURCE_DATE_EPOCH).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

std::map<std::string, std::string> Files(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    out[std::filesystem::relative(e.path(), dir).string()] = s.str();
  }
  return out;
}

TEST(SynthDeterminismTest, ThreadCountDoesNotChangeAnyByte) {
  setenv("SOURCE_DATE_EPOCH", "1700000000", 1);
  TempDir dir;
  const std::string out = dir.File("corpus");
  std::map<std::string, std::string> first;
  for (const char* threads : {"1", "2"}) {
    const auto r = RunDsag({"synth", "--out", out, "--format", "vibe", "--classes", "3",
                            "--per-class", "2", "--threads", threads, "--force"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto files = Files(out);
    ASSERT_TRUE(files.count("truth.h5"));
    ASSERT_TRUE(files.count("manifest.csv"));
    if (first.empty()) {
      first = files;
      continue;
    }
    ASSERT_EQ(files.size(), first.size());
    for (const auto& [name, bytes] : files) EXPECT_TRUE(first[name] == bytes) << name << " differs";
  }
  unsetenv("SOURCE_DATE_EPOCH");
}

}  // namespace
}  // namespace dsag::testing
