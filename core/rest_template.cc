#include "core/rest_template.h"

#include <cmath>
#include <map>
#include <string>

#include "core/error.h"

namespace dsag::core {
namespace {

// All lengths below are fractions of standing height H. Heights are measured
// from the floor; the template then moves the origin to the pelvis joint.

// Winter's figure: joint heights of the standing subject.
constexpr double kHipJointHeight = 0.530;  // Greater trochanter, taken as the hip centre.
constexpr double kKneeHeight = 0.285;
constexpr double kAnkleHeight = 0.039;
constexpr double kShoulderHeight = 0.818;
constexpr double kChinHeight = 0.870;
constexpr double kEyeHeight = 0.936;
// Winter's figure: widths and lengths.
constexpr double kHipWidth = 0.191;
constexpr double kShoulderWidth = 0.259;
constexpr double kFootLength = 0.152;
constexpr double kUpperArmLength = 0.186;
constexpr double kForearmLength = 0.146;
constexpr double kHandLength = 0.108;  // Wrist crease to the tip of the middle finger.

// Our own placement of the joint centres inside those extents.
// Hip centres sit well inside the hip width, about half of it apart.
constexpr double kHipHalfSpacing = 0.5 * 0.50 * kHipWidth;
// Shoulder centres sit inside the deltoids, about 77% of the shoulder width
// apart.
constexpr double kShoulderHalfSpacing = 0.5 * 0.77 * kShoulderWidth;
// The SMPL-family root lies between the hip centres and the lumbar spine.
constexpr double kPelvisAboveHips = 0.050;
constexpr double kPelvisHeight = kHipJointHeight + kPelvisAboveHips;
// The ball of the foot (the "foot" joint): just above the floor, a little over
// half a foot length ahead of the ankle.
constexpr double kBallHeight = 0.010;
constexpr double kBallAheadOfAnkle = 0.55 * kFootLength;
// The spine chain, heights of spine1..3 and the neck (base of the neck,
// slightly above the shoulders); the head joint (skull base) is between the
// chin and the eyes.
constexpr double kSpine1Height = kPelvisHeight + 0.065;
constexpr double kSpine2Height = kPelvisHeight + 0.140;
constexpr double kSpine3Height = kPelvisHeight + 0.175;
constexpr double kNeckHeight = kShoulderHeight + 0.020;
constexpr double kHeadHeight = 0.5 * (kChinHeight + kEyeHeight) + 0.007;
constexpr double kHeadForward = 0.010;
// Collars (sternoclavicular joints): beside the neck base, below the
// shoulders.
constexpr double kCollarHalfSpacing = 0.045;
constexpr double kCollarHeight = kShoulderHeight - 0.013;
// Face joints of SMPL-X relative to the head joint: the jaw hinge below and
// in front, the eyes 64 mm apart at 1.70 m.
constexpr double kJawBelowHead = 0.020;
constexpr double kJawForward = 0.015;
constexpr double kEyeHalfSpacing = 0.019;
constexpr double kEyeForward = 0.047;

// The hand, in fractions of the hand length L, relative to the wrist of the
// left hand: x along the arm (outwards), y up, z forward. Finger joints 1, 2,
// 3 are the knuckle (MCP), PIP and DIP of the four fingers; the thumb's are
// its CMC, MCP and IP joints.
struct FingerGeometry {
  const char* name;
  double knuckle_x, knuckle_z;  // MCP position in the palm.
  double proximal, middle;      // Phalanx lengths: joint 1 -> 2 and 2 -> 3.
};
constexpr FingerGeometry kFingers[] = {
    {"index", 0.45, 0.105, 0.230, 0.135},
    {"middle", 0.46, 0.035, 0.255, 0.160},
    {"ring", 0.44, -0.035, 0.235, 0.150},
    {"pinky", 0.40, -0.100, 0.185, 0.110},
};
// The thumb leaves the palm forwards and slightly below it.
constexpr double kThumb[3][3] = {
    {0.12, -0.03, 0.10},  // thumb1 (CMC).
    {0.30, -0.04, 0.25},  // thumb2 (MCP).
    {0.44, -0.04, 0.33},  // thumb3 (IP).
};

struct Point {
  double x, y, z;
};

// Positions of every SMPL-family joint by name, in fractions of H with the
// pelvis at the origin; right-side joints are the left ones mirrored in x.
std::map<std::string, Point> TemplateInHeights() {
  std::map<std::string, Point> p;
  auto h = [](double height_from_floor) { return height_from_floor - kPelvisHeight; };
  p["pelvis"] = {0, 0, 0};
  p["spine1"] = {0, h(kSpine1Height), 0};
  p["spine2"] = {0, h(kSpine2Height), 0};
  p["spine3"] = {0, h(kSpine3Height), 0};
  p["neck"] = {0, h(kNeckHeight), 0};
  p["head"] = {0, h(kHeadHeight), kHeadForward};
  p["jaw"] = {0, h(kHeadHeight) - kJawBelowHead, kHeadForward + kJawForward};
  p["left_hip"] = {kHipHalfSpacing, h(kHipJointHeight), 0};
  p["left_knee"] = {kHipHalfSpacing, h(kKneeHeight), 0};
  p["left_ankle"] = {kHipHalfSpacing, h(kAnkleHeight), 0};
  p["left_foot"] = {kHipHalfSpacing, h(kBallHeight), kBallAheadOfAnkle};
  p["left_collar"] = {kCollarHalfSpacing, h(kCollarHeight), 0};
  p["left_shoulder"] = {kShoulderHalfSpacing, h(kShoulderHeight), 0};
  const double elbow_x = kShoulderHalfSpacing + kUpperArmLength;
  const double wrist_x = elbow_x + kForearmLength;
  const double arm_y = h(kShoulderHeight);
  p["left_elbow"] = {elbow_x, arm_y, 0};
  p["left_wrist"] = {wrist_x, arm_y, 0};
  p["left_eye"] = {kEyeHalfSpacing, h(kEyeHeight), kHeadForward + kEyeForward};
  const double L = kHandLength;
  for (const FingerGeometry& f : kFingers) {
    const std::string base = std::string("left_") + f.name;
    const double x1 = wrist_x + L * f.knuckle_x;
    const double z = L * f.knuckle_z;
    p[base + "1"] = {x1, arm_y, z};
    p[base + "2"] = {x1 + L * f.proximal, arm_y, z};
    p[base + "3"] = {x1 + L * (f.proximal + f.middle), arm_y, z};
  }
  for (int k = 0; k < 3; ++k)
    p["left_thumb" + std::to_string(k + 1)] = {wrist_x + L * kThumb[k][0], arm_y + L * kThumb[k][1],
                                               L * kThumb[k][2]};
  // SMPL's hand joint (smpl24) is at the middle finger's knuckle.
  p["left_hand"] = p["left_middle1"];
  std::map<std::string, Point> mirrored;
  for (const auto& [name, q] : p)
    if (name.rfind("left_", 0) == 0) mirrored["right_" + name.substr(5)] = {-q.x, q.y, q.z};
  p.insert(mirrored.begin(), mirrored.end());
  return p;
}

}  // namespace

std::vector<double> RestJointPositions(const Skeleton& skeleton, double height_m) {
  if (!(height_m >= 0.3 && height_m <= 3.0))
    throw UsageError("rest template: height must be in [0.3, 3] m, found " +
                     std::to_string(height_m));
  if (skeleton.topology == Topology::kNtu25 || skeleton.topology == Topology::kH36m32)
    throw UsageError("rest template: no built-in template for " + skeleton.Id() +
                     " (its joints are not SMPL joints); use smplh52, smplx55 or smpl24");
  static const std::map<std::string, Point> kTemplate = TemplateInHeights();
  std::vector<double> out(3 * skeleton.num_joints());
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const auto it = kTemplate.find(skeleton.names[j]);
    if (it == kTemplate.end())
      throw UsageError("rest template: no template position for joint '" + skeleton.names[j] +
                       "' of " + skeleton.Id());
    out[3 * j + 0] = height_m * it->second.x;
    out[3 * j + 1] = height_m * it->second.y;
    out[3 * j + 2] = height_m * it->second.z;
  }
  return out;
}

std::vector<double> RestOffsets(const Skeleton& skeleton, double height_m) {
  const std::string problem = CheckSkeleton(skeleton);
  if (!problem.empty()) throw UsageError("rest template: " + problem);
  const std::vector<double> pos = RestJointPositions(skeleton, height_m);
  std::vector<double> offsets(pos.size(), 0.0);
  for (int j = 1; j < skeleton.num_joints(); ++j) {
    const int p = skeleton.parents[j];
    for (int k = 0; k < 3; ++k) offsets[3 * j + k] = pos[3 * j + k] - pos[3 * p + k];
  }
  return offsets;
}

}  // namespace dsag::core
