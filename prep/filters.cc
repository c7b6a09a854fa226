#include "prep/filters.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/rotation.h"

namespace dsag::prep {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kDeg = M_PI / 180.0;
const char kSource[] = "actor motion";
constexpr int kOutlierPasses = 3;  // OutlierFrames: see the loop there.

size_t Frames(const core::ActorMotion& m) { return m.valid.size(); }

// Joints per frame from the joints array; throws when it does not divide.
int JointCount(const core::ActorMotion& m) {
  const size_t T = Frames(m);
  if (T == 0) return 0;
  if (m.joints.size() % (3 * T) != 0)
    throw core::InputError(kSource, "joints",
                           "expected T x J x 3 values with T = " + std::to_string(T) + ", found " +
                               std::to_string(m.joints.size()));
  return static_cast<int>(m.joints.size() / (3 * T));
}

void CheckJoints(const core::ActorMotion& m, int J) {
  const size_t want = Frames(m) * static_cast<size_t>(J) * 3;
  if (m.joints.size() != want)
    throw core::InputError(
        kSource, "joints",
        "expected " + std::to_string(want) + " values (T = " + std::to_string(Frames(m)) +
            " x J = " + std::to_string(J) + " x 3), found " + std::to_string(m.joints.size()));
}

double Median(std::vector<double>* v) {
  const size_t n = v->size();
  std::sort(v->begin(), v->end());
  return n % 2 == 1 ? (*v)[n / 2] : 0.5 * ((*v)[n / 2 - 1] + (*v)[n / 2]);
}

Eigen::Vector3d Point(const std::vector<float>& a, size_t index) {
  return Eigen::Vector3d(a[3 * index], a[3 * index + 1], a[3 * index + 2]);
}

}  // namespace

double FacingAngleDeg(const core::Skeleton& skeleton, const core::ActorMotion& motion) {
  const int J = skeleton.num_joints();
  const int pelvis = skeleton.Find("pelvis");
  const int lhip = skeleton.Find("left_hip");
  const int rhip = skeleton.Find("right_hip");
  int spine = skeleton.Find("spine3");
  if (spine < 0) spine = skeleton.Find("neck");
  if (pelvis < 0 || lhip < 0 || rhip < 0 || spine < 0)
    throw core::UsageError("FacingAngleDeg: skeleton " + skeleton.Id() +
                           " lacks pelvis, left_hip, right_hip or spine3/neck");
  CheckJoints(motion, J);
  std::vector<double> angles;
  for (size_t t = 0; t < Frames(motion); ++t) {
    if (!motion.valid[t]) continue;
    const size_t base = t * J;
    const Eigen::Vector3d p = Point(motion.joints, base + pelvis);
    const Eigen::Vector3d forward =
        (Point(motion.joints, base + lhip) - Point(motion.joints, base + rhip))
            .cross(Point(motion.joints, base + spine) - p);
    const Eigen::Vector3d to_camera = -p;
    const double n = forward.norm() * to_camera.norm();
    if (!(n > 1e-12) || !std::isfinite(n)) continue;  // Degenerate or not finite.
    angles.push_back(std::acos(std::clamp(forward.dot(to_camera) / n, -1.0, 1.0)) / kDeg);
  }
  if (angles.empty()) return kNan;
  return Median(&angles);
}

double PairFacingAngleDeg(const core::Skeleton& skeleton, const core::ActorMotion& a,
                          const core::ActorMotion& b) {
  const int J = skeleton.num_joints();
  const int pelvis = skeleton.Find("pelvis");
  int spine = skeleton.Find("spine3");
  if (spine < 0) spine = skeleton.Find("neck");
  if (pelvis < 0 || spine < 0)
    throw core::UsageError("PairFacingAngleDeg: skeleton " + skeleton.Id() +
                           " lacks pelvis or spine3/neck");
  CheckJoints(a, J);
  CheckJoints(b, J);
  std::vector<double> angles;
  const size_t T = std::min(Frames(a), Frames(b));
  for (size_t t = 0; t < T; ++t) {
    if (!a.valid[t] || !b.valid[t]) continue;
    const size_t base = t * J;
    const Eigen::Vector3d pa = Point(a.joints, base + pelvis), pb = Point(b.joints, base + pelvis);
    const Eigen::Vector3d up =
        (Point(a.joints, base + spine) - pa) + (Point(b.joints, base + spine) - pb);
    const Eigen::Vector3d normal = (pb - pa).cross(up);
    const Eigen::Vector3d to_camera = -0.5 * (pa + pb);
    const double n = normal.norm() * to_camera.norm();
    if (!(n > 1e-12) || !std::isfinite(n)) continue;
    angles.push_back(std::acos(std::clamp(std::abs(normal.dot(to_camera)) / n, 0.0, 1.0)) / kDeg);
  }
  if (angles.empty()) return kNan;
  return Median(&angles);
}

double MinActorDistanceM(const core::ActorMotion& a, const core::ActorMotion& b, int num_joints,
                         double quantile) {
  if (!(quantile >= 0.0 && quantile <= 1.0))
    throw core::UsageError("MinActorDistanceM: quantile must be in [0, 1]");
  if (num_joints < 1) throw core::UsageError("MinActorDistanceM: num_joints must be >= 1");
  const int ja = JointCount(a), jb = JointCount(b);
  const size_t T = std::min(Frames(a), Frames(b));
  if (T > 0 && (num_joints > ja || num_joints > jb))
    throw core::InputError(kSource, "joints",
                           "expected at least " + std::to_string(num_joints) +
                               " joints per frame, found " + std::to_string(std::min(ja, jb)));
  std::vector<double> per_frame;
  for (size_t t = 0; t < T; ++t) {
    if (!a.valid[t] || !b.valid[t]) continue;
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < num_joints; ++i) {
      const Eigen::Vector3d x = Point(a.joints, t * ja + i);
      for (int j = 0; j < num_joints; ++j)
        best = std::min(best, (x - Point(b.joints, t * jb + j)).squaredNorm());
    }
    if (std::isfinite(best)) per_frame.push_back(std::sqrt(best));
  }
  if (per_frame.empty()) return kNan;
  std::sort(per_frame.begin(), per_frame.end());
  const double pos = quantile * (per_frame.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, per_frame.size() - 1);
  return per_frame[lo] + (pos - lo) * (per_frame[hi] - per_frame[lo]);
}

std::string OutlierOptions::Check() const {
  if (window < 1) return "outlier window must be >= 1";
  if (!(rotation_threshold_deg > 0.0 && rotation_threshold_deg <= 180.0))
    return "outlier rotation_threshold_deg must be in (0, 180]";
  if (min_joints < 1) return "outlier min_joints must be >= 1";
  if (!(root_threshold_m > 0.0)) return "outlier root_threshold_m must be > 0";
  return "";
}

std::vector<uint8_t> OutlierFrames(const core::Skeleton& skeleton, const core::ActorMotion& motion,
                                   const OutlierOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError(problem);
  const size_t T = Frames(motion);
  const int J = skeleton.num_joints();
  const size_t want = T * static_cast<size_t>(J) * 6;
  if (motion.rotations_6d.size() != want)
    throw core::InputError(kSource, "rotations_6d",
                           "expected " + std::to_string(want) +
                               " values (T = " + std::to_string(T) + " x J = " + std::to_string(J) +
                               " x 6), found " + std::to_string(motion.rotations_6d.size()));
  if (motion.root.size() != 3 * T)
    throw core::InputError(kSource, "root",
                           "expected " + std::to_string(3 * T) + " values (T x 3), found " +
                               std::to_string(motion.root.size()));
  const std::vector<int>& body = skeleton.body_joints;
  const size_t B = body.size();

  // Quaternions of the body joints of every valid frame.
  std::vector<int> frames;
  for (size_t t = 0; t < T; ++t)
    if (motion.valid[t]) frames.push_back(static_cast<int>(t));
  const int V = static_cast<int>(frames.size());
  std::vector<Eigen::Quaterniond> q(static_cast<size_t>(V) * B);
  for (int v = 0; v < V; ++v) {
    for (size_t b = 0; b < B; ++b) {
      double d[6], R[9], w[4];
      const float* s = &motion.rotations_6d[(static_cast<size_t>(frames[v]) * J + body[b]) * 6];
      for (int k = 0; k < 6; ++k) d[k] = s[k];
      core::SixdToRotationMatrix(d, R);
      core::RotationMatrixToQuaternion(R, w);
      q[v * B + b] = Eigen::Quaterniond(w[0], w[1], w[2], w[3]);
    }
  }
  auto root = [&](int v) { return Point(motion.root, frames[v]); };

  const double threshold = options.rotation_threshold_deg * kDeg;
  // One frame's verdict, comparing it with the usable frames around it.
  struct Reference {
    int lo, hi;
    double f;  // Slerp / lerp parameter from lo to hi at this frame.
  };
  std::vector<Reference> refs, root_refs;
  std::vector<int> before, after;
  std::vector<double> devs;
  auto judge = [&](int v, const std::vector<uint8_t>& usable) {
    before.clear();
    after.clear();
    for (int u = v - 1; u >= 0 && static_cast<int>(before.size()) < options.window; --u)
      if (usable[u]) before.push_back(u);
    for (int u = v + 1; u < V && static_cast<int>(after.size()) < options.window; ++u)
      if (usable[u]) after.push_back(u);
    refs.clear();
    root_refs.clear();
    auto at = [&](int lo, int hi) {
      return static_cast<double>(frames[v] - frames[lo]) / (frames[hi] - frames[lo]);
    };
    if (!before.empty() && !after.empty()) {
      // Every neighbour before paired with every one after, interpolated at
      // this frame: constant angular and linear velocity cancel out.
      for (int lo : before)
        for (int hi : after) refs.push_back({lo, hi, at(lo, hi)});
      root_refs = refs;
    } else {
      // A sequence end: rotations extrapolate from pairs of the neighbours
      // on the one side (or compare with the only one); the root, whose
      // depth is too noisy to extrapolate, is compared with the neighbours.
      const std::vector<int>& n = before.empty() ? after : before;
      if (n.empty()) return false;
      if (n.size() == 1) refs.push_back({n[0], n[0], 0.0});
      for (size_t i = 0; i < n.size(); ++i)
        for (size_t j = i + 1; j < n.size() && j <= 2; ++j)
          refs.push_back({n[i], n[j], at(n[i], n[j])});
      for (int u : n) root_refs.push_back({u, u, 0.0});
    }
    int deviating = 0;
    for (size_t b = 0; b < B; ++b) {
      devs.clear();
      for (const Reference& r : refs)
        devs.push_back(
            core::GeodesicAngle(core::Slerp(q[r.lo * B + b], q[r.hi * B + b], r.f), q[v * B + b]));
      if (Median(&devs) > threshold) ++deviating;
    }
    devs.clear();
    for (const Reference& r : root_refs)
      devs.push_back((root(r.lo) + r.f * (root(r.hi) - root(r.lo)) - root(v)).norm());
    return deviating >= options.min_joints || Median(&devs) > options.root_threshold_m;
  };
  // Each pass leaves out, as neighbours, the frames the previous one
  // flagged, so an outlier does not make the frames next to it look wrong;
  // a frame wrongly flagged beside two outliers is cleared in the pass after.
  std::vector<uint8_t> usable(V, 1), flagged(V, 0);
  for (int pass = 0; pass < kOutlierPasses; ++pass) {
    for (int v = 0; v < V; ++v) flagged[v] = judge(v, usable);
    for (int v = 0; v < V; ++v) usable[v] = !flagged[v];
  }
  std::vector<uint8_t> flags(T, 0);
  for (int v = 0; v < V; ++v) flags[frames[v]] = flagged[v];
  return flags;
}

double OutlierFraction(const core::Skeleton& skeleton, const core::ActorMotion& motion,
                       const OutlierOptions& options) {
  const std::vector<uint8_t> flags = OutlierFrames(skeleton, motion, options);
  const int valid = ObservedFrames(motion);
  if (valid == 0) return kNan;
  int flagged = 0;
  for (uint8_t f : flags) flagged += f;
  return static_cast<double>(flagged) / valid;
}

int LongestGapFrames(const core::ActorMotion& motion) {
  int longest = 0, run = 0;
  bool seen = false;
  for (uint8_t v : motion.valid) {
    if (v) {
      if (seen) longest = std::max(longest, run);
      seen = true;
      run = 0;
    } else {
      ++run;
    }
  }
  return longest;
}

int ObservedFrames(const core::ActorMotion& motion) {
  int n = 0;
  for (uint8_t v : motion.valid) n += v != 0;
  return n;
}

}  // namespace dsag::prep
