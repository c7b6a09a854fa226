#include "prep/compare.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "formats/dataset.h"

namespace dsag::prep {
namespace {

struct Rigid {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double rms = std::numeric_limits<double>::infinity();
  int64_t points = 0;
};

const float* JointAt(const core::ActorMotion& a, int64_t t, int j, int J) {
  return &a.joints[(static_cast<size_t>(t) * J + j) * 3];
}

// Kabsch: the rigid motion taking the candidate's joints onto the
// reference's, over the frames both observe, actors paired by `pair`.
Rigid FitRigid(const core::Sequence& cand, const core::Sequence& ref, int64_t offset, int64_t L,
               int J, const std::vector<int>& pair, bool rotate) {
  Eigen::Vector3d mc = Eigen::Vector3d::Zero(), mr = Eigen::Vector3d::Zero();
  int64_t n = 0;
  auto for_each = [&](auto&& f) {
    for (size_t p = 0; p < pair.size(); ++p) {
      const core::ActorMotion& c = cand.actors[p];
      const core::ActorMotion& r = ref.actors[pair[p]];
      for (int64_t u = 0; u < L; ++u) {
        if (!c.valid[u] || !r.valid[u + offset]) continue;
        for (int j = 0; j < J; ++j) {
          const float* x = JointAt(c, u, j, J);
          const float* y = JointAt(r, u + offset, j, J);
          f(Eigen::Vector3d(x[0], x[1], x[2]), Eigen::Vector3d(y[0], y[1], y[2]));
        }
      }
    }
  };
  for_each([&](const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
    mc += x;
    mr += y;
    ++n;
  });
  Rigid out;
  out.points = n;
  if (n == 0) return out;
  mc /= static_cast<double>(n);
  mr /= static_cast<double>(n);
  if (rotate) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for_each([&](const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
      H += (x - mc) * (y - mr).transpose();
    });
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
    out.R = svd.matrixV() * D * svd.matrixU().transpose();
    out.t = mr - out.R * mc;
  }
  double sse = 0;
  for_each([&](const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
    sse += (out.R * x + out.t - y).squaredNorm();
  });
  out.rms = std::sqrt(sse / static_cast<double>(n));
  return out;
}

// Frames [from, from + L) of an actor, joints moved by `rigid`.
core::ActorMotion Slice(const core::ActorMotion& a, int64_t from, int64_t L, int J,
                        const Rigid* rigid) {
  core::ActorMotion out;
  out.rest_offsets = a.rest_offsets;
  out.valid.assign(a.valid.begin() + from, a.valid.begin() + from + L);
  out.root.assign(a.root.begin() + from * 3, a.root.begin() + (from + L) * 3);
  out.joints.assign(a.joints.begin() + from * J * 3, a.joints.begin() + (from + L) * J * 3);
  if (!a.rotations_6d.empty())
    out.rotations_6d.assign(a.rotations_6d.begin() + from * J * 6,
                            a.rotations_6d.begin() + (from + L) * J * 6);
  if (rigid != nullptr)
    for (size_t i = 0; i + 2 < out.joints.size(); i += 3) {
      const Eigen::Vector3d x(out.joints[i], out.joints[i + 1], out.joints[i + 2]);
      const Eigen::Vector3d y = rigid->R * x + rigid->t;
      for (int k = 0; k < 3; ++k) out.joints[i + k] = static_cast<float>(y[k]);
    }
  return out;
}

}  // namespace

std::string CompareOptions::Check() const {
  if (align != "rigid" && align != "none")
    return "align must be rigid or none, got '" + align + "'";
  if (!(assignment_max_distance_m > 0)) return "assignment_max_distance_m must be positive";
  if (!(assignment_max_pose_error_m > 0)) return "assignment_max_pose_error_m must be positive";
  return evaluation.Check();
}

CompareReport CompareDatasets(const std::string& reference, const std::string& candidate,
                              const CompareOptions& options) {
  if (const std::string e = options.Check(); !e.empty())
    throw core::UsageError("compare options: " + e);
  const formats::DatasetReader ref(reference), cand(candidate);
  if (ref.skeleton().Id() != cand.skeleton().Id())
    throw core::InputError(candidate, "/skeleton",
                           "topology " + cand.skeleton().Id() + " differs from the reference's " +
                               ref.skeleton().Id());
  const core::Skeleton& skeleton = ref.skeleton();
  const int J = skeleton.num_joints();
  std::vector<int> body = skeleton.body_joints;
  if (body.empty())
    for (int j = 0; j < J; ++j) body.push_back(j);
  CompareReport report;
  report.reference_sequences = ref.num_sequences();
  report.candidate_sequences = cand.num_sequences();
  refine::ErrorAccumulator total;
  int64_t order_ok = 0;
  std::vector<uint8_t> seen(static_cast<size_t>(ref.num_sequences()), 0);
  for (int64_t i = 0; i < cand.num_sequences(); ++i) {
    const int64_t k = ref.IndexOf(cand.metadata()[i].name);
    if (k < 0) {
      ++report.extra;
      continue;
    }
    seen[k] = 1;
    const core::Sequence c = cand.ReadSequence(i);
    const core::Sequence r = ref.ReadSequence(k);
    SequenceComparison sc;
    sc.name = c.name;
    const auto start = c.columns.find("filter_start_frame");
    sc.offset = start == c.columns.end() ? 0 : static_cast<int64_t>(start->second);
    const int64_t L = std::min<int64_t>(c.num_frames, r.num_frames - sc.offset);
    ++report.matched;
    if (L <= 0 || sc.offset < 0) {
      report.sequences.push_back(sc);
      continue;
    }
    const size_t P = std::min(c.actors.size(), r.actors.size());
    std::vector<std::vector<int>> pairings = {{}};
    for (size_t p = 0; p < P; ++p) pairings[0].push_back(static_cast<int>(p));
    if (P == 2) pairings.push_back({1, 0});
    Rigid best;
    size_t best_pairing = 0;
    for (size_t q = 0; q < pairings.size(); ++q) {
      const Rigid fit = FitRigid(c, r, sc.offset, L, J, pairings[q], options.align == "rigid");
      if (fit.rms < best.rms) best = fit, best_pairing = q;
    }
    const std::vector<int>& pair = pairings[best_pairing];
    sc.swapped = best_pairing == 1;
    sc.alignment_rms_mm = std::isfinite(best.rms) ? 1000 * best.rms : 0;
    if (c.actors.size() == 2 && r.actors.size() == 2) {
      ++report.two_actor_sequences;
      order_ok += !sc.swapped;
    }
    refine::ErrorAccumulator seq_errors;
    std::vector<core::ActorMotion> truth(r.actors.size());
    for (size_t q = 0; q < r.actors.size(); ++q)
      truth[q] = Slice(r.actors[q], sc.offset, L, J, nullptr);
    // An estimator without hands (VIBE) has rest-pose fingers: no finger measure.
    const auto no_fingers = c.columns.find("filter_no_fingers");
    const bool fingers = no_fingers == c.columns.end() || no_fingers->second == 0;
    for (size_t p = 0; p < P; ++p) {
      core::ActorMotion a = Slice(c.actors[p], 0, L, J, &best);
      if (!fingers) a.rotations_6d.clear();
      seq_errors.Add(
          refine::CompareActor(skeleton, a, truth[pair[p]], nullptr, options.evaluation));
      for (int64_t u = 0; u < L; ++u) {
        if (!a.valid[u]) continue;
        ++sc.actor_frames;
        int nearest = -1;
        double nearest_d = std::numeric_limits<double>::infinity();
        for (size_t q = 0; q < truth.size(); ++q) {
          if (!truth[q].valid[u]) continue;
          double d2 = 0;
          for (int x = 0; x < 3; ++x) {
            const double d = a.joints[u * J * 3 + x] - truth[q].joints[u * J * 3 + x];
            d2 += d * d;
          }
          if (d2 < nearest_d) nearest_d = d2, nearest = static_cast<int>(q);
        }
        bool ok = nearest == pair[p] && std::sqrt(nearest_d) <= options.assignment_max_distance_m;
        if (ok) {
          // The same person moves like it: root-aligned body pose close too.
          const core::ActorMotion& mate = truth[pair[p]];
          const size_t base = static_cast<size_t>(u) * J * 3;
          double sum = 0;
          for (const int j : body) {
            double d2 = 0;
            for (int x = 0; x < 3; ++x) {
              const double d = (a.joints[base + 3 * j + x] - a.joints[base + x]) -
                               (mate.joints[base + 3 * j + x] - mate.joints[base + x]);
              d2 += d * d;
            }
            sum += std::sqrt(d2);
          }
          ok = sum / static_cast<double>(body.size()) <= options.assignment_max_pose_error_m;
        }
        sc.assigned_frames += ok;
      }
    }
    // Unpaired candidate actors (more than the reference has) are wrong people.
    for (size_t p = P; p < c.actors.size(); ++p)
      for (int64_t u = 0; u < L; ++u) sc.actor_frames += c.actors[p].valid[u];
    sc.errors = seq_errors.Mean();
    total.Add(sc.errors);
    report.actor_frames += sc.actor_frames;
    report.assigned_frames += sc.assigned_frames;
    report.sequences.push_back(std::move(sc));
  }
  // Each sequence's mean carries its counts, so this weights by frames.
  report.errors = total.Mean();
  for (int64_t k = 0; k < ref.num_sequences(); ++k)
    if (!seen[k]) {
      ++report.missing;
      if (report.missing_names.size() < 20) report.missing_names.push_back(ref.metadata()[k].name);
    }
  if (report.actor_frames > 0)
    report.actor_assignment_accuracy =
        static_cast<double>(report.assigned_frames) / static_cast<double>(report.actor_frames);
  if (report.two_actor_sequences > 0)
    report.actor_order_accuracy =
        static_cast<double>(order_ok) / static_cast<double>(report.two_actor_sequences);
  return report;
}

}  // namespace dsag::prep
