// The writers' guard (cli/output_guard.h): path checks and output locks.
#include "cli/output_guard.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"

namespace dsag::cli {
namespace {

namespace fs = std::filesystem;

class OutputGuardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("dsag-guard-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "in" / "sub");
    std::ofstream(dir_ / "in" / "a.npz") << "x";
    std::ofstream(dir_ / "m.csv") << "x";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& rel) const { return (dir_ / rel).string(); }
  fs::path dir_;
};

TEST_F(OutputGuardTest, RefusesOutputsOverOrInsideInputs) {
  const std::vector<GuardedInput> inputs = {{P("in"), "--in"}, {P("m.csv"), "--manifest"}};
  EXPECT_EQ(CheckOutputPaths({{P("out.h5"), "--out"}}, inputs), "");
  EXPECT_NE(CheckOutputPaths({{P("in/x.h5"), "--out"}}, inputs).find("inside the input folder --in"),
            std::string::npos);
  EXPECT_NE(CheckOutputPaths({{P("in/sub/deeper/x.h5"), "--out"}}, inputs).find("inside"),
            std::string::npos);
  EXPECT_NE(CheckOutputPaths({{P("m.csv"), "--out"}}, inputs).find("is the input --manifest"),
            std::string::npos);
  EXPECT_NE(CheckOutputPaths({{P("in/./sub/../a.npz"), "--out"}}, inputs).find("inside"),
            std::string::npos);
  // A sibling whose name starts like the input folder is outside it.
  EXPECT_EQ(CheckOutputPaths({{P("in2/x.h5"), "--out"}}, inputs), "");
  EXPECT_EQ(CheckOutputPaths({{P("in.h5"), "--out"}}, inputs), "");
  EXPECT_NE(CheckOutputPaths({{"", "--out"}}, inputs).find("--out is empty"), std::string::npos);
  EXPECT_NE(CheckOutputPaths({{P("a.h5"), "--out"}, {P("./a.h5"), "--logits"}}, {}).find("is also --out"),
            std::string::npos);
}

TEST_F(OutputGuardTest, LinksAreResolved) {
  fs::create_directory_symlink(P("in"), P("link"));
  fs::create_symlink(P("m.csv"), P("m-link.csv"));
  EXPECT_NE(CheckOutputPaths({{P("in/x.h5"), "--out"}}, {{P("link"), "--in"}}).find("inside"),
            std::string::npos);
  EXPECT_NE(CheckOutputPaths({{P("m-link.csv"), "--out"}}, {{P("m.csv"), "--manifest"}}).find("itself"),
            std::string::npos);
}

TEST_F(OutputGuardTest, InPlaceRewriteOnlyWhereAllowed) {
  std::ofstream(P("d.h5")) << "x";
  EXPECT_EQ(CheckOutputPaths({{P("d.h5"), "--out"}}, {{P("d.h5"), "--in", true}}), "");
  EXPECT_NE(CheckOutputPaths({{P("d.h5"), "--out"}}, {{P("d.h5"), "--in"}}), "");
}

TEST_F(OutputGuardTest, ASecondWriterIsRefusedNamingThePid) {
  const std::string out = P("x.h5");
  {
    OutputGuard first({{out, "--out"}}, {});
    EXPECT_TRUE(fs::exists(out + ".lock"));
    std::ifstream pid(out + ".lock");
    long holder = 0;
    pid >> holder;
    EXPECT_EQ(holder, ::getpid());
    try {
      OutputGuard second({{out, "--out"}}, {});
      ADD_FAILURE() << "the second guard took a held lock";
    } catch (const core::UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("pid " + std::to_string(::getpid())), std::string::npos)
          << e.what();
    }
    // The refused guard left the holder's lock in place.
    EXPECT_TRUE(fs::exists(out + ".lock"));
  }
  EXPECT_FALSE(fs::exists(out + ".lock"));
  OutputGuard again({{out, "--out"}}, {});
}

TEST_F(OutputGuardTest, AStaleLockIsTakenOver) {
  const std::string out = P("x.h5");
  std::ofstream(out + ".lock") << "999999999\n";
  {
    OutputGuard guard({{out, "--out"}}, {});
    std::ifstream pid(out + ".lock");
    long holder = 0;
    pid >> holder;
    EXPECT_EQ(holder, ::getpid());
  }
  EXPECT_FALSE(fs::exists(out + ".lock"));
}

TEST_F(OutputGuardTest, FolderOutputsAreMadeFileOutputsNeedTheirFolder) {
  EXPECT_THROW(OutputGuard({{P("no/such/x.h5"), "--out"}}, {}), core::UsageError);
  OutputGuard run({{P("runs/a/"), "--out", true}}, {});
  EXPECT_TRUE(fs::exists(P("runs/a.lock")));
  EXPECT_EQ(LockPathOf("runs/a/"), "runs/a.lock");
}

}  // namespace
}  // namespace dsag::cli
