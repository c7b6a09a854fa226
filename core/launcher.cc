#include "core/launcher.h"

#include <cstdlib>

#include "core/error.h"

namespace dsag::core {
namespace {

int ParseInt(const std::string& name, const std::string& text, int lo, int hi) {
  size_t used = 0;
  long v = 0;
  try {
    v = std::stol(text, &used, 10);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || v < lo || v > hi)
    throw UsageError(name + "=" + text + ": expected a whole number in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
  return static_cast<int>(v);
}

}  // namespace

std::string FirstHostOfNodeList(const std::string& list) {
  if (list.empty()) throw UsageError("the SLURM node list is empty");
  // The first entry ends at a comma outside brackets.
  size_t end = 0;
  int depth = 0;
  for (; end < list.size(); ++end) {
    if (list[end] == '[') ++depth;
    if (list[end] == ']') --depth;
    if (depth < 0) break;
    if (list[end] == ',' && depth == 0) break;
  }
  const std::string first = list.substr(0, end);
  const size_t open = first.find('[');
  if (depth != 0 || first.empty() || open == 0)
    throw UsageError("SLURM node list '" + list + "': cannot read its first host");
  if (open == std::string::npos) return first;
  const size_t close = first.find(']', open);
  if (close == std::string::npos || close != first.size() - 1)
    throw UsageError("SLURM node list '" + list + "': cannot read its first host");
  // The first range's first number, zero padding kept ("03-05" -> "03").
  std::string range = first.substr(open + 1, close - open - 1);
  range = range.substr(0, range.find_first_of(",-"));
  if (range.empty() || range.find_first_not_of("0123456789") != std::string::npos)
    throw UsageError("SLURM node list '" + list + "': cannot read its first host");
  return first.substr(0, open) + range;
}

LaunchInfo LaunchInfoFromEnvironment(
    const std::function<std::optional<std::string>(const std::string&)>& getenv) {
  LaunchInfo info;
  const auto get = [&](const char* name) { return getenv(name); };
  const int kMaxRanks = 1 << 20;
  // An escape hatch for a command run inside an allocation but not as one
  // of its tasks (e.g. the batch script of an sbatch job before srun).
  if (const auto off = get("DSAG_DISTRIBUTED"); off && *off == "0") {
    info.launcher = "none (DSAG_DISTRIBUTED=0)";
    return info;
  }
  // One launcher's world size, rank and local rank variables.
  const auto read_ranks = [&](const char* world_var, const std::string& world, const char* rank_var,
                              const char* local_var) {
    info.world_size = ParseInt(world_var, world, 1, kMaxRanks);
    const auto rank = get(rank_var);
    if (!rank) throw UsageError(std::string(world_var) + "=" + world + " is set but " + rank_var + " is not");
    info.rank = ParseInt(rank_var, *rank, 0, info.world_size - 1);
    if (const auto local = get(local_var)) info.local_rank = ParseInt(local_var, *local, 0, kMaxRanks);
  };
  if (const auto world = get("WORLD_SIZE")) {
    info.launcher = "torchrun";
    read_ranks("WORLD_SIZE", *world, "RANK", "LOCAL_RANK");
    if (const auto addr = get("MASTER_ADDR")) info.master_addr = *addr;
    else if (info.world_size > 1) throw UsageError("WORLD_SIZE=" + *world + " is set but MASTER_ADDR is not");
  } else if (const auto ntasks = get("SLURM_NTASKS")) {
    info.launcher = "slurm";
    read_ranks("SLURM_NTASKS", *ntasks, "SLURM_PROCID", "SLURM_LOCALID");
    if (const auto addr = get("MASTER_ADDR")) {
      info.master_addr = *addr;
    } else if (info.world_size > 1) {
      auto nodes = get("SLURM_STEP_NODELIST");
      if (!nodes) nodes = get("SLURM_JOB_NODELIST");
      if (!nodes) nodes = get("SLURM_NODELIST");
      if (!nodes)
        throw UsageError("SLURM_NTASKS=" + *ntasks + " is set but neither MASTER_ADDR nor a SLURM node list is");
      info.master_addr = FirstHostOfNodeList(*nodes);
    }
  } else if (get("RANK") || get("SLURM_PROCID")) {
    throw UsageError(std::string(get("RANK") ? "RANK" : "SLURM_PROCID") +
                     " is set without WORLD_SIZE / SLURM_NTASKS");
  }
  if (const auto port = get("MASTER_PORT")) info.master_port = ParseInt("MASTER_PORT", *port, 1, 65535);
  if (const auto t = get("DSAG_RENDEZVOUS_TIMEOUT"))
    info.rendezvous_timeout_s = ParseInt("DSAG_RENDEZVOUS_TIMEOUT", *t, 1, 86400);
  if (info.master_addr.empty()) throw UsageError("MASTER_ADDR is empty");
  return info;
}

LaunchInfo LaunchInfoFromEnvironment() {
  return LaunchInfoFromEnvironment([](const std::string& name) -> std::optional<std::string> {
    const char* v = std::getenv(name.c_str());
    if (!v) return std::nullopt;
    return std::string(v);
  });
}

}  // namespace dsag::core

namespace dsag::core {

std::vector<int64_t> ShardOfRank(const std::vector<int64_t>& order, int rank, int world) {
  if (world < 1 || rank < 0 || rank >= world) throw UsageError("ShardOfRank: rank outside [0, world)");
  std::vector<int64_t> out;
  if (order.empty()) return out;
  const int64_t n = static_cast<int64_t>(order.size());
  const int64_t per_rank = (n + world - 1) / world;
  for (int64_t k = 0; k < per_rank; ++k) out.push_back(order[(k * world + rank) % n]);
  return out;
}

}  // namespace dsag::core
