// The launcher's environment (torchrun, SLURM) as dsag reads it, and the
// shard of an epoch each rank trains on.
#include "core/launcher.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/error.h"

namespace dsag::core {
namespace {

LaunchInfo From(const std::map<std::string, std::string>& env) {
  return LaunchInfoFromEnvironment([&](const std::string& k) -> std::optional<std::string> {
    const auto it = env.find(k);
    if (it == env.end()) return std::nullopt;
    return it->second;
  });
}

TEST(Launcher, NoLauncherIsOneProcess) {
  const LaunchInfo i = From({});
  EXPECT_EQ(i.world_size, 1);
  EXPECT_EQ(i.rank, 0);
  EXPECT_FALSE(i.distributed());
  EXPECT_EQ(i.launcher, "none");
}

TEST(Launcher, TorchrunsVariables) {
  const LaunchInfo i = From({{"RANK", "3"}, {"WORLD_SIZE", "8"}, {"LOCAL_RANK", "1"},
                             {"MASTER_ADDR", "10.0.0.2"}, {"MASTER_PORT", "29600"}});
  EXPECT_EQ(i.rank, 3);
  EXPECT_EQ(i.world_size, 8);
  EXPECT_EQ(i.local_rank, 1);
  EXPECT_EQ(i.master_addr, "10.0.0.2");
  EXPECT_EQ(i.master_port, 29600);
  EXPECT_EQ(i.launcher, "torchrun");
  EXPECT_TRUE(i.distributed());
  // torchrun inside a SLURM allocation: torchrun's win.
  EXPECT_EQ(From({{"RANK", "1"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}, {"SLURM_NTASKS", "4"},
                  {"SLURM_PROCID", "0"}})
                .rank,
            1);
}

TEST(Launcher, SlurmsVariablesAndTheMasterFromTheNodeList) {
  const LaunchInfo i = From({{"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "16"}, {"SLURM_LOCALID", "1"},
                             {"SLURM_JOB_NODELIST", "gpu[03-05,07],cpu1"}});
  EXPECT_EQ(i.rank, 5);
  EXPECT_EQ(i.world_size, 16);
  EXPECT_EQ(i.local_rank, 1);
  EXPECT_EQ(i.master_addr, "gpu03");
  EXPECT_EQ(i.master_port, 29500);
  EXPECT_EQ(i.launcher, "slurm");
  // The step's list wins over the job's; MASTER_ADDR over both.
  EXPECT_EQ(From({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}, {"SLURM_STEP_NODELIST", "n7"},
                  {"SLURM_JOB_NODELIST", "n1"}})
                .master_addr,
            "n7");
  EXPECT_EQ(From({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}, {"MASTER_ADDR", "m"}, {"SLURM_JOB_NODELIST", "n1"}})
                .master_addr,
            "m");
  EXPECT_EQ(FirstHostOfNodeList("node7,node8"), "node7");
  EXPECT_EQ(FirstHostOfNodeList("a-b[1-2]"), "a-b1");
  EXPECT_EQ(FirstHostOfNodeList("c[009]"), "c009");
  for (const char* bad : {"", "[1-2]", "n[1-2", "n[x]", "n[1]x"})
    EXPECT_THROW(FirstHostOfNodeList(bad), UsageError) << bad;
}

TEST(Launcher, WhatAUserGetsWrongIsNamed) {
  const auto message = [](const std::map<std::string, std::string>& env) {
    try {
      From(env);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({{"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}}).find("RANK is not"), std::string::npos);
  EXPECT_NE(message({{"WORLD_SIZE", "2"}, {"RANK", "2"}, {"MASTER_ADDR", "h"}}).find("RANK=2"), std::string::npos);
  EXPECT_NE(message({{"WORLD_SIZE", "two"}, {"RANK", "0"}}).find("WORLD_SIZE=two"), std::string::npos);
  EXPECT_NE(message({{"WORLD_SIZE", "2"}, {"RANK", "0"}}).find("MASTER_ADDR"), std::string::npos);
  EXPECT_NE(message({{"WORLD_SIZE", "2"}, {"RANK", "0"}, {"MASTER_ADDR", "h"}, {"MASTER_PORT", "70000"}})
                .find("MASTER_PORT=70000"),
            std::string::npos);
  EXPECT_NE(message({{"RANK", "1"}}).find("without WORLD_SIZE"), std::string::npos);
  EXPECT_NE(message({{"SLURM_NTASKS", "2"}, {"SLURM_PROCID", "0"}}).find("node list"), std::string::npos);
  // DSAG_DISTRIBUTED=0: one process whatever else is set.
  EXPECT_EQ(From({{"SLURM_NTASKS", "4"}, {"SLURM_PROCID", "2"}, {"DSAG_DISTRIBUTED", "0"}}).world_size, 1);
}

TEST(Launcher, ShardsCoverTheEpochWithEqualCounts) {
  std::vector<int64_t> order = {9, 3, 7, 1, 5, 0, 2};  // 7 rows over 3 ranks: 3 each, 2 repeated
  std::multiset<int64_t> all;
  for (int r = 0; r < 3; ++r) {
    const auto s = ShardOfRank(order, r, 3);
    EXPECT_EQ(s.size(), 3u);
    all.insert(s.begin(), s.end());
  }
  for (int64_t v : order) EXPECT_GE(all.count(v), 1u) << v;
  EXPECT_EQ(ShardOfRank(order, 0, 3), (std::vector<int64_t>{9, 1, 2}));
  EXPECT_EQ(ShardOfRank(order, 2, 3), (std::vector<int64_t>{7, 0, 3}));  // padded with the first rows
  EXPECT_EQ(ShardOfRank(order, 0, 1), order);
  EXPECT_THROW(ShardOfRank(order, 3, 3), UsageError);
}

}  // namespace
}  // namespace dsag::core
