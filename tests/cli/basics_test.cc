// The dsag front end: dispatch, exit codes, version.
#include <gtest/gtest.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

TEST(CliTest, NoCommandPrintsUsageAndFails) {
  const auto r = RunDsag({});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("usage: dsag <command>"), std::string::npos) << r.err;
}

TEST(CliTest, UnknownCommandFailsNamingIt) {
  const auto r = RunDsag({"frobnicate"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown command 'frobnicate'"), std::string::npos) << r.err;
}

TEST(CliTest, HelpListsEveryCommand) {
  const auto r = RunDsag({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* c :
       {"version", "synth", "refine", "inspect", "validate", "render", "metrics", "demo"})
    EXPECT_NE(r.out.find(c), std::string::npos) << c;
}

TEST(CliTest, VersionJsonNamesEveryLibraryAndThreads) {
  const auto r = RunDsag({"version", "--json", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"dsag", "git_sha", "ceres", "hdf5", "libtorch", "opencv", "eigen", "tbb", "zlib", "device"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["threads"], 2);
  EXPECT_EQ(j["torch_threads"], 2);
  EXPECT_EQ(j["ceres"].get<std::string>().substr(0, 2), "2.");
  EXPECT_EQ(j["hdf5"].get<std::string>().substr(0, 4), "1.10");
}

// The revision is taken at build time, not when CMake first ran: after a
// commit and a rebuild, outputs name the new commit.
TEST(CliTest, VersionNamesTheRevisionOfTheSourceTree) {
  std::string head;
  if (RunShell("git -C '" + SourcePath("") + "' rev-parse --short=12 HEAD 2>/dev/null", &head) != 0)
    GTEST_SKIP() << "the source tree is not a git checkout";
  while (!head.empty() && (head.back() == '\n' || head.back() == ' ')) head.pop_back();
  const auto r = RunDsag({"version", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string sha = nlohmann::json::parse(r.out)["git_sha"].get<std::string>();
  EXPECT_EQ(sha.substr(0, 12), head) << "rebuild after committing: the binary names another revision";
  const std::string rest = sha.substr(std::min<size_t>(12, sha.size()));
  EXPECT_TRUE(rest.empty() || rest == "-dirty") << sha;
}

TEST(CliTest, BadFlagValueIsAUsageError) {
  const auto r = RunDsag({"version", "--threads", "-3"});
  EXPECT_EQ(r.exit_code, 1);
}

}  // namespace
}  // namespace dsag::testing
