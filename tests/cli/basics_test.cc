// The dsag front end: dispatch, exit codes, version.
#include <gtest/gtest.h>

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

TEST(CliTest, BadFlagValueIsAUsageError) {
  const auto r = RunDsag({"version", "--threads", "-3"});
  EXPECT_EQ(r.exit_code, 1);
}

}  // namespace
}  // namespace dsag::testing
