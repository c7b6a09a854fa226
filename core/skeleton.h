// Skeleton topologies: joint names, parents and index sets (PROTOCOL.md §1).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace dsag::core {

enum class Topology { kSmplh52, kSmplx55, kSmpl24, kNtu25, kH36m32 };

// Where the parent table comes from. kDsagRelease reproduces the two wrong
// finger parents of the DSAG release (parents[23] = 20, parents[38] = 21) and
// exists only to compare against files made by that code.
enum class Compat { kStandard, kDsagRelease };

struct Skeleton {
  Topology topology = Topology::kSmplh52;
  Compat compat = Compat::kStandard;
  std::vector<std::string> names;
  std::vector<int> parents;      // -1 for the root.
  std::vector<int> body_joints;  // Indices of the body joints (no fingers).
  std::vector<int> hand_joints;  // Finger joints, left hand then right hand.
  int left_wrist = -1;
  int right_wrist = -1;

  int num_joints() const { return static_cast<int>(parents.size()); }
  // Index of a joint by name, or -1.
  int Find(std::string_view name) const;
  // The topology name as stored in files ("smplh52", ...), with
  // "+dsag-release" appended for the compatibility variant.
  std::string Id() const;
};

Skeleton MakeSkeleton(Topology topology, Compat compat = Compat::kStandard);

// Parses "smplh52", "smplx55", "smpl24", "ntu25", "h36m32" and
// "smplh52+dsag-release".
// Throws UsageError for anything else.
Skeleton SkeletonFromId(std::string_view id);

std::string_view TopologyName(Topology topology);

// Checks that parents form a tree rooted at joint 0 and that names are unique.
// Returns an empty string when sound, else the reason.
std::string CheckSkeleton(const Skeleton& skeleton);

// True when parents[j] < j for every non-root joint, which forward kinematics
// needs (every SMPL-family topology; not ntu25, whose Kinect order is not).
bool IsTopologicallyOrdered(const Skeleton& skeleton);

// SMPL-X (55) index of each smplh52 joint: [0..21] + [25..54].
const std::vector<int>& Smplh52FromSmplx55();

}  // namespace dsag::core
