#include "refine/refiner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <filesystem>

#include "core/error.h"
#include "core/rotation.h"
#include "formats/dataset.h"
#include "refine/evaluation.h"
#include "refine/single_axis.h"
#include "refine/synthetic.h"

namespace dsag::refine {
namespace {

constexpr double kRadToDeg = 57.29577951308232;
const float kNaN = std::numeric_limits<float>::quiet_NaN();

const core::Skeleton& Smplh52() {
  static const core::Skeleton s = core::MakeSkeleton(core::Topology::kSmplh52);
  return s;
}

SyntheticTrack Track(int64_t frames, uint32_t seed, double drop_rate = 0.0) {
  SyntheticTrackOptions o;
  o.num_frames = frames;
  o.seed = seed;
  o.drop_rate = drop_rate;
  return MakeSyntheticTrack(Smplh52(), o);
}

bool AllFinite(const core::ActorMotion& m) {
  for (float v : m.rotations_6d)
    if (!std::isfinite(v)) return false;
  for (float v : m.root)
    if (!std::isfinite(v)) return false;
  for (float v : m.joints)
    if (!std::isfinite(v)) return false;
  return true;
}

MotionErrors Refined(const SyntheticTrack& t, const std::string& method,
                     RefineSummary* summary = nullptr) {
  RefineOptions o;
  o.method = method;
  core::ActorMotion m = t.observed;
  const RefineSummary s = RefineActor(Smplh52(), &m, o);
  if (summary != nullptr) *summary = s;
  return CompareActor(Smplh52(), m, t.truth, t.observed.valid.data());
}

// The codes refine writes are the ones the dataset format names (format 2's
// `codes` attributes): one table, two users.
TEST(RefineTest, StatusAndTerminationCodesAreTheFormatsNames) {
  const auto* status = formats::ColumnCodes("refine_status");
  ASSERT_NE(status, nullptr);
  for (const formats::ColumnCode& c : *status)
    EXPECT_STREQ(StatusName(static_cast<RefineStatus>(c.value)), c.name);
  EXPECT_EQ(formats::ColumnCodes("refine_p3_status"), status);
  const auto* termination = formats::ColumnCodes("refine_p0_termination");
  ASSERT_NE(termination, nullptr);
  EXPECT_STREQ(termination->at(1).name, "convergence");  // 0, as RefineSequence writes
  EXPECT_EQ(termination->at(1).value, 0);
  EXPECT_EQ(formats::ColumnCodes("refine_p0_final_cost"), nullptr);
  EXPECT_EQ(formats::ColumnCodes("refine_px_status"), nullptr);
}

TEST(RefineTest, ReducesPositionAndAccelerationErrorOfNoisyTracks) {
  ErrorAccumulator raw, ceres, savgol, one_euro;
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    const SyntheticTrack t = Track(120, seed, 0.02);
    raw.Add(CompareActor(Smplh52(), t.observed, t.truth, t.observed.valid.data()));
    RefineSummary s;
    ceres.Add(Refined(t, "ceres", &s));
    EXPECT_EQ(s.status, RefineStatus::kOk) << s.message;
    EXPECT_LT(s.final_cost, s.initial_cost);
    EXPECT_GT(s.iterations, 0);
    savgol.Add(Refined(t, "savgol"));
    one_euro.Add(Refined(t, "one-euro"));
  }
  const MotionErrors r = raw.Mean(), c = ceres.Mean(), g = savgol.Mean(), e = one_euro.Mean();
  EXPECT_LT(c.mpjpe_mm, 0.7 * r.mpjpe_mm) << "raw " << r.mpjpe_mm << " ceres " << c.mpjpe_mm;
  EXPECT_LT(c.accel_error_mm, 0.2 * r.accel_error_mm)
      << "raw " << r.accel_error_mm << " ceres " << c.accel_error_mm;
  EXPECT_LT(c.mpjpe_mm, g.mpjpe_mm);
  EXPECT_LT(c.mpjpe_mm, e.mpjpe_mm);
  EXPECT_LT(c.accel_error_mm, g.accel_error_mm);
  EXPECT_LT(c.accel_error_mm, e.accel_error_mm);
  EXPECT_LT(c.finger_off_axis_deg, 1.0);
  EXPECT_GT(r.finger_off_axis_deg, 3.0);
}

// Axis error (degrees) of every refined finger joint against the truth.
std::vector<double> AxisErrors(const core::ActorMotion& m, const SyntheticTrack& t, int64_t T) {
  std::vector<double> R(m.rotations_6d.begin(), m.rotations_6d.end());
  std::vector<double> M(T * 52 * 9);
  core::SixdToRotationMatrices(R.data(), T * 52, M.data());
  const auto chains = FingerChains(Smplh52());
  std::vector<double> out;
  for (size_t c = 0; c < chains.size(); ++c)
    for (int i = 0; i < 3; ++i) {
      const SingleAxisFit fit = FitSingleAxis(M.data() + 9 * chains[c][i], T, 52 * 9, nullptr);
      out.push_back(std::acos(std::min(1.0, std::abs(fit.axis.dot(t.finger_axes[3 * c + i])))) *
                    kRadToDeg);
    }
  return out;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

TEST(RefineTest, HingePriorKeepsTheAxisWhenEstimatesTwistAboutTheBone) {
  SyntheticTrackOptions so;
  so.num_frames = 150;
  so.seed = 10;
  so.finger_twist_deg = 20;
  const SyntheticTrack t = MakeSyntheticTrack(Smplh52(), so);
  RefineOptions with, without;
  without.finger_axis_bone_weight = 0;
  core::ActorMotion a = t.observed, b = t.observed;
  RefineActor(Smplh52(), &a, with);
  RefineActor(Smplh52(), &b, without);
  const double prior = Mean(AxisErrors(a, t, 150)), none = Mean(AxisErrors(b, t, 150));
  EXPECT_LT(prior, 5.0);
  EXPECT_LT(prior, 0.7 * none) << "with the prior " << prior << ", without " << none;
}

TEST(RefineTest, RecoversFingerAxesWithinFiveDegrees) {
  const SyntheticTrack t = Track(150, 9);
  RefineOptions o;
  core::ActorMotion m = t.observed;
  const RefineSummary s = RefineActor(Smplh52(), &m, o);
  ASSERT_EQ(s.status, RefineStatus::kOk);
  EXPECT_GT(s.off_axis_raw_deg, 3.0);
  EXPECT_LT(s.off_axis_deg, 0.1);
  // Each refined finger joint turns about one axis: compare with the truth's.
  const std::vector<double> errors = AxisErrors(m, t, 150);
  EXPECT_LT(Mean(errors), 5.0);
  EXPECT_LT(*std::max_element(errors.begin(), errors.end()), 10.0);
}

TEST(RefineTest, FillsGapsFromTheSmoothnessTerms) {
  SyntheticTrack t = Track(100, 4);
  for (int f = 40; f < 50; ++f) t.observed.valid[f] = 0;
  // Garbage in the missed frames must not leak into the result.
  for (int f = 40; f < 50; ++f) t.observed.root[3 * f] = 50.0f;
  RefineOptions o;
  core::ActorMotion m = t.observed;
  const RefineSummary s = RefineActor(Smplh52(), &m, o);
  EXPECT_EQ(s.status, RefineStatus::kOk);
  EXPECT_EQ(s.filled_frames, 10);
  EXPECT_EQ(s.segments, 1);
  for (int f = 40; f < 50; ++f) EXPECT_EQ(m.valid[f], 1) << f;
  std::vector<uint8_t> gap(100, 0);
  for (int f = 40; f < 50; ++f) gap[f] = 1;
  const MotionErrors g = CompareActor(Smplh52(), m, t.truth, gap.data());
  const MotionErrors observed =
      CompareActor(Smplh52(), t.observed, t.truth, t.observed.valid.data());
  EXPECT_EQ(g.frames, 10);
  // Ten missed frames of this motion are guessed about as well as the
  // estimator sees the others.
  EXPECT_LT(g.mpjpe_mm, observed.mpjpe_mm);
  for (int f = 40; f < 50; ++f) EXPECT_LT(std::abs(m.root[3 * f] - t.truth.root[3 * f]), 0.05f);
}

TEST(RefineTest, ThirtyFrameGapIsFilledAndALongerOneSplitsTheTrack) {
  for (int gap : {30, 31}) {
    SyntheticTrack t = Track(120, 6);
    for (int f = 40; f < 40 + gap; ++f) t.observed.valid[f] = 0;
    core::ActorMotion m = t.observed;
    const RefineSummary s = RefineActor(Smplh52(), &m, RefineOptions());
    EXPECT_EQ(s.status, RefineStatus::kOk) << gap;
    EXPECT_EQ(s.segments, gap == 30 ? 1 : 2) << gap;
    EXPECT_EQ(s.filled_frames, gap == 30 ? 30 : 0) << gap;
    EXPECT_EQ(m.valid[55], gap == 30 ? 1 : 0) << gap;
    EXPECT_TRUE(AllFinite(m));
  }
}

TEST(RefineTest, NonFiniteFramesAreSkippedAndCounted) {
  SyntheticTrack t = Track(60, 2);
  const int J = 52;
  for (int f = 20; f < 25; ++f)
    for (int k = 0; k < J * 6; ++k) t.observed.rotations_6d[f * J * 6 + k] = kNaN;
  t.observed.joints[30 * J * 3 + 5] = kNaN;
  core::ActorMotion m = t.observed;
  const RefineSummary s = RefineActor(Smplh52(), &m, RefineOptions());
  EXPECT_EQ(s.status, RefineStatus::kOk);
  EXPECT_EQ(s.unusable_frames, 6);
  EXPECT_EQ(s.filled_frames, 6);
  EXPECT_TRUE(AllFinite(m));
  EXPECT_EQ(m.valid[22], 1);
}

TEST(RefineTest, AllNanTrackIsEmptyButFinite) {
  SyntheticTrack t = Track(20, 3);
  for (float& v : t.observed.rotations_6d) v = kNaN;
  for (float& v : t.observed.root) v = kNaN;
  core::ActorMotion m = t.observed;
  const RefineSummary s = RefineActor(Smplh52(), &m, RefineOptions());
  EXPECT_EQ(s.status, RefineStatus::kEmpty);
  EXPECT_EQ(s.unusable_frames, 20);
  EXPECT_TRUE(AllFinite(m));
  for (uint8_t v : m.valid) EXPECT_EQ(v, 0);
  EXPECT_EQ(m.rotations_6d.size(), 20u * 52 * 6);
}

TEST(RefineTest, SingleFrameAndZeroLengthTracksAreLeftAlone) {
  SyntheticTrack t = Track(1, 3);
  core::ActorMotion m = t.observed;
  RefineSummary s = RefineActor(Smplh52(), &m, RefineOptions());
  EXPECT_EQ(s.status, RefineStatus::kTooShort);
  for (size_t i = 0; i < m.rotations_6d.size(); ++i)
    EXPECT_NEAR(m.rotations_6d[i], t.observed.rotations_6d[i], 1e-6);
  EXPECT_EQ(m.valid[0], 1);

  core::ActorMotion empty;
  empty.rest_offsets = t.observed.rest_offsets;
  s = RefineActor(Smplh52(), &empty, RefineOptions());
  EXPECT_EQ(s.status, RefineStatus::kEmpty);
  EXPECT_EQ(s.num_frames, 0);
  EXPECT_TRUE(empty.rotations_6d.empty());
}

TEST(RefineTest, WrongSizesThrowInputErrorNamingTheField) {
  SyntheticTrack t = Track(10, 3);
  core::ActorMotion m = t.observed;
  m.rotations_6d.resize(m.rotations_6d.size() - 6);
  try {
    RefineActor(Smplh52(), &m, RefineOptions());
    FAIL() << "accepted";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "rotations_6d");
  }
  m = t.observed;
  m.rest_offsets.clear();
  EXPECT_THROW(RefineActor(Smplh52(), &m, RefineOptions()), core::InputError);
  RefineOptions bad;
  bad.method = "kalman";
  m = t.observed;
  EXPECT_THROW(RefineActor(Smplh52(), &m, bad), core::UsageError);
}

core::Sequence TwoActorSequence() {
  core::Sequence s;
  s.name = "S001C001P001R001A050";
  s.label = 0;
  s.num_frames = 80;
  s.actors.push_back(Track(80, 21).observed);
  core::ActorMotion second = Track(80, 22).observed;
  for (int f = 0; f < 40; ++f) second.valid[f] = 0;  // Enters half way through.
  s.actors.push_back(second);
  return s;
}

TEST(RefineTest, ActorMissingForHalfTheSequenceIsRefinedWhereSeen) {
  core::Sequence s = TwoActorSequence();
  const SequenceSummary summary = RefineSequence(Smplh52(), &s, RefineOptions());
  ASSERT_EQ(summary.actors.size(), 2u);
  EXPECT_EQ(summary.status, RefineStatus::kOk);
  EXPECT_FALSE(summary.rejected);
  EXPECT_EQ(summary.actors[1].observed_frames, 40);
  EXPECT_EQ(summary.actors[1].segments, 1);
  for (int f = 0; f < 40; ++f) EXPECT_EQ(s.actors[1].valid[f], 0) << f;
  for (int f = 40; f < 80; ++f) EXPECT_EQ(s.actors[1].valid[f], 1) << f;
  EXPECT_TRUE(AllFinite(s.actors[1]));
  // The summary is stored in the sequence's columns.
  EXPECT_EQ(s.columns.at("refine_method"), 1);
  EXPECT_EQ(s.columns.at("refine_status"), 0);
  EXPECT_EQ(s.columns.at("refine_p1_segments"), 1);
  EXPECT_EQ(s.columns.at("refine_p1_termination"), 0);
  EXPECT_GT(s.columns.at("refine_p0_initial_cost"), s.columns.at("refine_p0_final_cost"));
  EXPECT_GT(s.columns.at("refine_p0_iterations"), 0);
  EXPECT_GT(s.columns.at("refine_p0_off_axis_raw_deg"), 1.0);
  EXPECT_LT(s.columns.at("refine_p0_off_axis_deg"), 0.1);
}

core::Dataset Corpus(int n) {
  core::Dataset d;
  d.skeleton = Smplh52();
  d.class_names = {"a"};
  d.class_source_ids = {1};
  for (int i = 0; i < n; ++i) {
    core::Sequence s;
    s.name = "S001C001P001R001A00" + std::to_string(i);
    s.label = 0;
    s.num_frames = 50;
    s.actors.push_back(Track(50, 100 + i, 0.05).observed);
    d.sequences.push_back(std::move(s));
  }
  return d;
}

TEST(RefineTest, FailedSolvesAreKeptFlaggedOrRejectedAsConfigured) {
  RefineOptions o;
  o.max_iterations = 1;            // Cannot converge in one step ...
  o.accept_not_converged = false;  // ... and that counts as a failure.
  core::Dataset kept = Corpus(2);
  const core::ActorMotion raw = kept.sequences[0].actors[0];
  DatasetRefineReport r = RefineDataset(&kept, o);
  EXPECT_EQ(r.failed, 2);
  ASSERT_EQ(kept.sequences.size(), 2u);
  EXPECT_EQ(kept.sequences[0].columns.at("refine_status"), 2);
  EXPECT_EQ(kept.sequences[0].columns.at("refine_p0_termination"), 1);
  // Kept unrefined: the estimate itself on the observed frames.
  for (int f = 0; f < 50; ++f) {
    if (!raw.valid[f]) continue;
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(kept.sequences[0].actors[0].root[3 * f + k], raw.root[3 * f + k], 1e-6);
  }
  o.on_failure = "reject";
  core::Dataset rejected = Corpus(2);
  r = RefineDataset(&rejected, o);
  EXPECT_EQ(r.rejected, 2);
  EXPECT_TRUE(rejected.sequences.empty());
  ASSERT_EQ(rejected.rejects.size(), 2u);
  EXPECT_EQ(rejected.rejects[0].reason, "refine_failed");
  EXPECT_EQ(rejected.rejects[0].name, "S001C001P001R001A000");
}

TEST(RefineTest, MalformedSequenceIsRejectedAndTheOthersGoOn) {
  core::Dataset d = Corpus(3);
  d.sequences[1].actors[0].root.pop_back();
  const DatasetRefineReport r = RefineDataset(&d, RefineOptions());
  EXPECT_EQ(r.rejected, 1);
  EXPECT_EQ(r.ok, 2);
  ASSERT_EQ(d.sequences.size(), 2u);
  ASSERT_EQ(d.rejects.size(), 1u);
  EXPECT_EQ(d.rejects[0].reason, "refine_bad_input");
  EXPECT_NE(d.rejects[0].detail.find("root"), std::string::npos) << d.rejects[0].detail;
}

TEST(RefineTest, SameResultWhateverTheThreadCount) {
  RefineOptions one, two;
  one.threads = 1;
  two.threads = 2;
  core::Dataset a = Corpus(6), b = Corpus(6);
  RefineDataset(&a, one);
  RefineDataset(&b, two);
  ASSERT_EQ(a.sequences.size(), b.sequences.size());
  for (size_t i = 0; i < a.sequences.size(); ++i) {
    EXPECT_EQ(a.sequences[i].actors[0].rotations_6d, b.sequences[i].actors[0].rotations_6d);
    EXPECT_EQ(a.sequences[i].actors[0].root, b.sequences[i].actors[0].root);
    EXPECT_EQ(a.sequences[i].columns.at("refine_p0_final_cost"),
              b.sequences[i].columns.at("refine_p0_final_cost"));
  }
}

TEST(RefineTest, MethodNoneOnlyCleansAndSummarises) {
  const SyntheticTrack t = Track(30, 8, 0.1);
  RefineOptions o;
  o.method = "none";
  core::ActorMotion m = t.observed;
  const RefineSummary s = RefineActor(Smplh52(), &m, o);
  EXPECT_EQ(s.status, RefineStatus::kUnrefined);
  EXPECT_EQ(m.valid, t.observed.valid);
  for (size_t i = 0; i < m.root.size(); ++i) EXPECT_EQ(m.root[i], t.observed.root[i]);
}

TEST(RefineTest, FreeAndKeptFingersAreNotSingleAxis) {
  const SyntheticTrack t = Track(60, 12);
  for (const char* mode : {"free", "keep"}) {
    RefineOptions o;
    o.fingers = mode;
    core::ActorMotion m = t.observed;
    const RefineSummary s = RefineActor(Smplh52(), &m, o);
    EXPECT_EQ(s.status, RefineStatus::kOk) << mode;
    EXPECT_GT(s.off_axis_deg, 1.0) << mode;
    if (std::string(mode) == "keep") {
      EXPECT_NEAR(s.off_axis_deg, s.off_axis_raw_deg, 1e-3);
    }
  }
}

TEST(RefineTest, AutodiffAndAnalyticDerivativesGiveTheSameRefinement) {
  const SyntheticTrack t = Track(40, 13, 0.05);
  RefineOptions a, b;
  b.derivatives = "autodiff";
  core::ActorMotion ma = t.observed, mb = t.observed;
  const RefineSummary sa = RefineActor(Smplh52(), &ma, a);
  const RefineSummary sb = RefineActor(Smplh52(), &mb, b);
  EXPECT_NEAR(sa.final_cost, sb.final_cost, 1e-6 * sa.final_cost);
  for (size_t i = 0; i < ma.joints.size(); ++i) ASSERT_NEAR(ma.joints[i], mb.joints[i], 1e-5) << i;
}

TEST(RefineTest, FkPositionTermsRefineToo) {
  const SyntheticTrack t = Track(40, 14);
  for (const char* solver : {"sparse_normal_cholesky", "cgnr"}) {
    RefineOptions o;
    o.position_weight = 20;
    o.position_acceleration_weight = 30;
    o.linear_solver = solver;
    RefineSummary s;
    core::ActorMotion m = t.observed;
    s = RefineActor(Smplh52(), &m, o);
    EXPECT_NE(s.status, RefineStatus::kFailed) << solver << " " << s.message;
    const MotionErrors raw = CompareActor(Smplh52(), t.observed, t.truth);
    const MotionErrors e = CompareActor(Smplh52(), m, t.truth);
    EXPECT_LT(e.mpjpe_mm, raw.mpjpe_mm) << solver;
    EXPECT_LT(e.accel_error_mm, 0.3 * raw.accel_error_mm) << solver;
  }
}

TEST(RefineTest, RefinedDatasetWritesValidatesAndReadsBack) {
  core::Dataset d = Corpus(2);
  d.sequences.push_back(TwoActorSequence());
  RefineDataset(&d, RefineOptions());
  const std::string path =
      (std::filesystem::temp_directory_path() / "dsag_refine_roundtrip.h5").string();
  formats::WriteDataset(path, d);
  const formats::ValidationReport report = formats::ValidateDataset(path);
  EXPECT_TRUE(report.ok) << report.Summary();
  const core::Dataset back = formats::ReadDataset(path);
  std::filesystem::remove(path);
  ASSERT_EQ(back.sequences.size(), 3u);
  const auto& c = back.sequences[2].columns;
  EXPECT_EQ(c.at("refine_p1_segments"), 1);
  EXPECT_EQ(c.at("refine_status"), 0);
  EXPECT_DOUBLE_EQ(c.at("refine_p0_final_cost"), d.sequences[2].columns.at("refine_p0_final_cost"));
  // A one-actor sequence has no second-actor columns.
  EXPECT_EQ(back.sequences[0].columns.count("refine_p1_status"), 0u);
  EXPECT_EQ(back.sequences[2].actors[1].valid, d.sequences[2].actors[1].valid);
}

TEST(RefineTest, Ntu25CannotBeRefined) {
  const core::Skeleton ntu = core::MakeSkeleton(core::Topology::kNtu25);
  core::ActorMotion m;
  m.valid.assign(2, 1);
  m.rotations_6d.assign(2 * 25 * 6, 0.0f);
  m.root.assign(6, 0.0f);
  m.rest_offsets.assign(75, 0.0f);
  EXPECT_THROW(RefineActor(ntu, &m, RefineOptions()), core::InputError);
}

}  // namespace
}  // namespace dsag::refine
