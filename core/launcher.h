// Where a process stands in a data-parallel job, read from the launcher's
// environment: torchrun's (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR,
// MASTER_PORT) or SLURM's (SLURM_PROCID, SLURM_NTASKS, SLURM_LOCALID and the
// master from SLURM_STEP_NODELIST / SLURM_JOB_NODELIST). Plain C++: the
// commands read it before they load libtorch.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>
#include <cstdint>

namespace dsag::core {

struct LaunchInfo {
  int rank = 0, world_size = 1, local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  std::string launcher = "none";  // "none" | "torchrun" | "slurm"
  // How long a rank waits for the others at the rendezvous
  // (DSAG_RENDEZVOUS_TIMEOUT, seconds).
  int rendezvous_timeout_s = 300;
  bool distributed() const { return world_size > 1; }
};

// `getenv` is the lookup (std::getenv in the commands; a map in tests).
// torchrun's variables win over SLURM's (torchrun inside an salloc sets
// both). UsageError naming the variable for a value that is not a number,
// a rank outside [0, world size), a world size without a rank, or a
// node list it cannot read. DSAG_DISTRIBUTED=0 ignores them all (one
// process: a command run in an allocation's batch script, not by srun).
LaunchInfo LaunchInfoFromEnvironment(
    const std::function<std::optional<std::string>(const std::string&)>& getenv);
LaunchInfo LaunchInfoFromEnvironment();

// The first host of a SLURM node list: "gpu[03-05,07],cpu1" -> "gpu03",
// "node7,node8" -> "node7", "a-b[1-2]" -> "a-b1". UsageError for an empty
// or malformed list.
std::string FirstHostOfNodeList(const std::string& list);

}  // namespace dsag::core

namespace dsag::core {

// The rows rank `rank` of `world` trains on in an epoch whose shuffled order
// is `order` (the same on every rank), as PyTorch's DistributedSampler
// (drop_last=False): the order padded with its own first rows to a multiple
// of `world`, then every world-th row from `rank`. Every rank gets the same
// count, so they run the same number of steps.
std::vector<int64_t> ShardOfRank(const std::vector<int64_t>& order, int rank, int world);

}  // namespace dsag::core
