#include "core/skeleton.h"

#include <set>

#include "core/error.h"

namespace dsag::core {
namespace {

const std::vector<std::string> kBodyNames = {
    "pelvis",     "left_hip",    "right_hip",    "spine1",     "left_knee",     "right_knee",
    "spine2",     "left_ankle",  "right_ankle",  "spine3",     "left_foot",     "right_foot",
    "neck",       "left_collar", "right_collar", "head",       "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist",   "right_wrist"};

const std::vector<int> kBodyParents = {-1, 0, 0, 0, 1,  2,  3,  4,  5,  6,  7,
                                       8,  9, 9, 9, 12, 13, 14, 16, 17, 18, 19};

// Finger order inside one hand (SMPL-X / SMPL-H): index, middle, pinky, ring, thumb.
const std::vector<std::string> kFingers = {"index", "middle", "pinky", "ring", "thumb"};

std::vector<std::string> HandNames(const std::string& side) {
  std::vector<std::string> names;
  for (const auto& finger : kFingers)
    for (int k = 1; k <= 3; ++k) names.push_back(side + "_" + finger + std::to_string(k));
  return names;
}

// Parents of a 15-joint hand whose wrist is `wrist` and whose first finger
// joint has index `first`: each finger is a chain wrist -> 1 -> 2 -> 3.
void AppendHandParents(int wrist, int first, std::vector<int>* parents) {
  for (int f = 0; f < 5; ++f) {
    const int base = first + 3 * f;
    parents->push_back(wrist);
    parents->push_back(base);
    parents->push_back(base + 1);
  }
}

std::vector<int> Range(int begin, int end) {
  std::vector<int> out;
  for (int i = begin; i < end; ++i) out.push_back(i);
  return out;
}

}  // namespace

int Skeleton::Find(std::string_view name) const {
  for (int j = 0; j < num_joints(); ++j)
    if (names[j] == name) return j;
  return -1;
}

std::string Skeleton::Id() const {
  std::string id(TopologyName(topology));
  if (compat == Compat::kDsagRelease) id += "+dsag-release";
  return id;
}

std::string_view TopologyName(Topology topology) {
  switch (topology) {
    case Topology::kSmplh52:
      return "smplh52";
    case Topology::kSmplx55:
      return "smplx55";
    case Topology::kSmpl24:
      return "smpl24";
    case Topology::kNtu25:
      return "ntu25";
    case Topology::kH36m32:
      return "h36m32";
  }
  return "unknown";
}

Skeleton MakeSkeleton(Topology topology, Compat compat) {
  Skeleton s;
  s.topology = topology;
  s.compat = compat;
  switch (topology) {
    case Topology::kSmplh52: {
      s.names = kBodyNames;
      s.parents = kBodyParents;
      for (const auto& n : HandNames("left")) s.names.push_back(n);
      for (const auto& n : HandNames("right")) s.names.push_back(n);
      AppendHandParents(20, 22, &s.parents);
      AppendHandParents(21, 37, &s.parents);
      if (compat == Compat::kDsagRelease) {
        s.parents[23] = 20;
        s.parents[38] = 21;
      }
      s.body_joints = Range(0, 22);
      s.hand_joints = Range(22, 52);
      s.left_wrist = 20;
      s.right_wrist = 21;
      break;
    }
    case Topology::kSmplx55: {
      s.names = kBodyNames;
      s.parents = kBodyParents;
      s.names.insert(s.names.end(), {"jaw", "left_eye", "right_eye"});
      s.parents.insert(s.parents.end(), {15, 15, 15});
      for (const auto& n : HandNames("left")) s.names.push_back(n);
      for (const auto& n : HandNames("right")) s.names.push_back(n);
      AppendHandParents(20, 25, &s.parents);
      AppendHandParents(21, 40, &s.parents);
      s.body_joints = Range(0, 22);
      s.hand_joints = Range(25, 55);
      s.left_wrist = 20;
      s.right_wrist = 21;
      break;
    }
    case Topology::kSmpl24: {
      s.names = kBodyNames;
      s.parents = kBodyParents;
      s.names.insert(s.names.end(), {"left_hand", "right_hand"});
      s.parents.insert(s.parents.end(), {20, 21});
      s.body_joints = Range(0, 22);
      s.hand_joints = {22, 23};
      s.left_wrist = 20;
      s.right_wrist = 21;
      break;
    }
    case Topology::kNtu25: {
      s.names = {"spine_base",     "spine_mid",     "neck",       "head",           "left_shoulder",
                 "left_elbow",     "left_wrist",    "left_hand",  "right_shoulder", "right_elbow",
                 "right_wrist",    "right_hand",    "left_hip",   "left_knee",      "left_ankle",
                 "left_foot",      "right_hip",     "right_knee", "right_ankle",    "right_foot",
                 "spine_shoulder", "left_hand_tip", "left_thumb", "right_hand_tip", "right_thumb"};
      // Kinect v2 bone list, rooted at SpineBase.
      s.parents = {-1, 0,  20, 2, 20, 4,  5,  6, 20, 8, 9,  10, 0,
                   12, 13, 14, 0, 16, 17, 18, 1, 7,  7, 11, 11};
      s.body_joints = Range(0, 21);
      s.hand_joints = {21, 22, 23, 24};
      s.left_wrist = 6;
      s.right_wrist = 10;
      break;
    }
    case Topology::kH36m32: {
      // Human3.6M's 32 mocap joints in VideoPose3D's order (its h36m_skeleton
      // parents); names after the SMPL joint each stands for ("ankle" is
      // H3.6M's Foot, "foot" its ToeBase; *_site are end sites).
      s.names = {"pelvis",        "right_hip",      "right_knee",      "right_ankle",
                 "right_foot",    "right_toe_site", "left_hip",        "left_knee",
                 "left_ankle",    "left_foot",      "left_toe_site",   "spine",
                 "thorax",        "neck",           "head",            "head_site",
                 "left_collar",   "left_shoulder",  "left_elbow",      "left_wrist",
                 "left_thumb",    "left_thumb_site", "left_hand",      "left_hand_site",
                 "right_collar",  "right_shoulder", "right_elbow",     "right_wrist",
                 "right_thumb",   "right_thumb_site", "right_hand",    "right_hand_site"};
      s.parents = {-1, 0,  1,  2,  3,  4,  0,  6,  7,  8,  9,  0,  11, 12, 13, 14,
                   12, 16, 17, 18, 19, 20, 19, 22, 12, 24, 25, 26, 27, 28, 27, 30};
      s.body_joints = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
                       16, 17, 18, 19, 24, 25, 26, 27};
      s.hand_joints = {20, 21, 22, 23, 28, 29, 30, 31};
      s.left_wrist = 19;
      s.right_wrist = 27;
      break;
    }
  }
  return s;
}

Skeleton SkeletonFromId(std::string_view id) {
  if (id == "smplh52") return MakeSkeleton(Topology::kSmplh52);
  if (id == "smplh52+dsag-release") return MakeSkeleton(Topology::kSmplh52, Compat::kDsagRelease);
  if (id == "smplx55") return MakeSkeleton(Topology::kSmplx55);
  if (id == "smpl24") return MakeSkeleton(Topology::kSmpl24);
  if (id == "ntu25") return MakeSkeleton(Topology::kNtu25);
  if (id == "h36m32") return MakeSkeleton(Topology::kH36m32);
  throw UsageError("unknown skeleton topology '" + std::string(id) +
                   "' (expected smplh52, smplh52+dsag-release, smplx55, smpl24, ntu25 or h36m32)");
}

std::string CheckSkeleton(const Skeleton& s) {
  const int n = s.num_joints();
  if (s.names.size() != s.parents.size()) return "names and parents differ in length";
  if (n == 0 || s.parents[0] != -1) return "joint 0 must be the root (parent -1)";
  // Range-check every parent before walking any chain, so a walk never
  // indexes outside the table.
  for (int j = 1; j < n; ++j)
    if (s.parents[j] < 0 || s.parents[j] >= n || s.parents[j] == j)
      return "parent of joint " + std::to_string(j) + " is out of range";
  for (int j = 1; j < n; ++j) {
    // Walking up from j must reach the root within n steps (no cycle).
    int k = j, steps = 0;
    while (k != 0 && steps++ <= n) k = s.parents[k];
    if (k != 0) return "joint " + std::to_string(j) + " is on a cycle";
  }
  std::set<std::string> seen(s.names.begin(), s.names.end());
  if (seen.size() != s.names.size()) return "joint names are not unique";
  return "";
}

bool IsTopologicallyOrdered(const Skeleton& s) {
  for (int j = 1; j < s.num_joints(); ++j)
    if (s.parents[j] < 0 || s.parents[j] >= j) return false;
  return true;
}

const std::vector<int>& Smplh52FromSmplx55() {
  static const std::vector<int> kMap = [] {
    std::vector<int> m = Range(0, 22);
    for (int i = 25; i < 55; ++i) m.push_back(i);
    return m;
  }();
  return kMap;
}

}  // namespace dsag::core
