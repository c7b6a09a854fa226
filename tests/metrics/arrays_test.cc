#include "metrics/arrays.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "metrics/files.h"
#include "metrics/report.h"
#include "tests/metrics/interop.h"

namespace dsag::metrics {
namespace {

using testing::RunPythonCode;
using testing::RunReference;
using testing::ScratchDir;
using testing::SourceDir;

std::string Fixture(const std::string& name) {
  return (SourceDir() / "tests" / "fixtures" / "a2m" / name).string();
}

// Runs numpy code with `d` bound to the scratch folder (a str ending in '/').
std::string Numpy(const ScratchDir& dir, const std::string& body) {
  return RunPythonCode("import numpy as np\nd = '" + dir.File("") + "'\n" + body, dir);
}

template <typename Fn>
std::string ErrorOf(Fn&& fn) {
  try {
    fn();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ArraysTest, ReadsTheActionToMotionOutputAsItIs) {
  const MotionArray joints = LoadMotionArray(Fixture("a2m_humanact12_generated_joints.npy"));
  EXPECT_EQ(joints.n, 20);
  EXPECT_EQ(joints.frames, 60);
  EXPECT_EQ(joints.dim, 72);
  ScratchDir dir;
  const std::string value = RunPythonCode("import numpy as np\na = np.load('" +
                                              Fixture("a2m_humanact12_generated_joints.npy") +
                                              "')\nprint(repr(float(a[13, 41, 70])))\n",
                                          dir);
  EXPECT_DOUBLE_EQ(joints.values[(13 * 60 + 41) * 72 + 70], std::stod(value));
  const std::vector<int64_t> labels =
      LoadLabels(Fixture("a2m_humanact12_generated_labels.npy"), 20, 12);
  EXPECT_EQ(labels[0], 2);
  EXPECT_EQ(labels[19], 3);
}

TEST(ArraysTest, MmdOfTheFixturesHalvesMatchesTheReference) {
  const MotionArray joints = LoadMotionArray(Fixture("a2m_humanact12_generated_joints.npy"));
  const auto rows = joints.View().rows;
  const RowMatrix first = rows.topRows(10), second = rows.bottomRows(10);
  const MmdResult ours = ComputeMmd({first, 60}, {second, 60}, {}, {}, MmdOptions());
  ScratchDir dir;
  testing::WriteRaw(dir.File("x.bin"), first);
  testing::WriteRaw(dir.File("y.bin"), second);
  const nlohmann::json ref = RunReference("mmd --variant dsag --x " + dir.File("x.bin") + " --y " +
                                          dir.File("y.bin") + " --shape 10,60,72");
  EXPECT_NEAR(ours.mmd_a, ref["mmd_a"].get<double>(), 1e-10 * ref["mmd_a"].get<double>());
  EXPECT_NEAR(ours.mmd_s, ref["mmd_s"].get<double>(), 1e-10 * ref["mmd_s"].get<double>());
}

TEST(ArraysTest, NormalisesJointAndActorLayoutsInAnyOrder) {
  ScratchDir dir;
  Numpy(dir,
        "a = np.arange(2 * 3 * 4 * 3, dtype=np.float64).reshape(2, 3, 4, 3)\n"
        "np.save(d + 'j.npy', np.asfortranarray(a))\n"
        "b = np.arange(2 * 3 * 2 * 4 * 3, dtype=np.float32).reshape(2, 3, 2, 4, 3)\n"
        "np.save(d + 'p.npy', b)\n");
  const MotionArray j = LoadMotionArray(dir.File("j.npy"));
  EXPECT_EQ(j.frames, 3);
  EXPECT_EQ(j.dim, 12);
  for (size_t i = 0; i < j.values.size(); ++i) ASSERT_EQ(j.values[i], static_cast<double>(i));
  const MotionArray p = LoadMotionArray(dir.File("p.npy"));
  EXPECT_EQ(p.dim, 24);
  EXPECT_EQ(p.values[47], 47.0);  // Frame-major: sequence 0, frame 1, value 23.
}

TEST(ArraysTest, NonFiniteValueNamesFileAndIndex) {
  ScratchDir dir;
  Numpy(dir,
        "a = np.zeros((3, 4, 5, 3), dtype=np.float32)\na[1, 2, 3, 0] = np.nan\n"
        "np.save(d + 'nan.npy', a)\n"
        "f = np.ones((4, 2))\nf[3, 1] = np.inf\nnp.save(d + 'inf.npy', f)\n");
  const std::string error = ErrorOf([&] { LoadMotionArray(dir.File("nan.npy")); });
  EXPECT_NE(error.find(dir.File("nan.npy")), std::string::npos) << error;
  EXPECT_NE(error.find("(1, 2, 3, 0)"), std::string::npos) << error;
  const std::string feature_error = ErrorOf([&] { LoadFeatures(dir.File("inf.npy")); });
  EXPECT_NE(feature_error.find("(3, 1)"), std::string::npos) << feature_error;
}

TEST(ArraysTest, RejectsObjectDtypeIntegerJointsAndUnknownLayouts) {
  ScratchDir dir;
  Numpy(dir,
        "np.save(d + 'obj.npy', np.array([None, 1], dtype=object), allow_pickle=True)\n"
        "np.save(d + 'int.npy', np.zeros((2, 3, 4), dtype=np.int32))\n"
        "np.save(d + 'two.npy', np.zeros((2, 3, 4, 2)))\n"
        "np.save(d + 'flat.npy', np.zeros((2, 3)))\n");
  EXPECT_THROW(LoadMotionArray(dir.File("obj.npy")), core::InputError);
  EXPECT_NE(ErrorOf([&] { LoadMotionArray(dir.File("int.npy")); }).find("int32"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { LoadMotionArray(dir.File("two.npy")); }).find("(2, 3, 4, 2)"),
            std::string::npos);
  EXPECT_THROW(LoadMotionArray(dir.File("flat.npy")), core::InputError);
  EXPECT_THROW(LoadFeatures(dir.File("obj.npy")), core::InputError);
}

TEST(ArraysTest, LabelsMustBeIntegersInRangeOnePerSequence) {
  ScratchDir dir;
  Numpy(dir,
        "np.save(d + 'f.npy', np.array([0.0, 1.0]))\n"
        "np.save(d + 'l.npy', np.array([0, 3, 1], dtype=np.int64))\n"
        "np.save(d + 'neg.npy', np.array([0, -2], dtype=np.int32))\n");
  EXPECT_NE(ErrorOf([&] { LoadLabels(dir.File("f.npy"), 2, 0); }).find("float64"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { LoadLabels(dir.File("l.npy"), 3, 3); }).find("label 3 at index 1"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { LoadLabels(dir.File("l.npy"), 4, 0); }).find("expected 4 labels"),
            std::string::npos);
  EXPECT_THROW(LoadLabels(dir.File("neg.npy"), 2, 0), core::InputError);
  EXPECT_EQ(LoadLabels(dir.File("l.npy"), 3, 0), (std::vector<int64_t>{0, 3, 1}));
}

TEST(ArraysTest, LayoutMismatchNamesBothFiles) {
  ScratchDir dir;
  Numpy(dir,
        "np.save(d + 'a.npy', np.zeros((2, 10, 24, 3)))\n"
        "np.save(d + 'b.npy', np.zeros((2, 12, 24, 3)))\n"
        "np.save(d + 'c.npy', np.zeros((2, 10, 22, 3)))\n");
  const MotionArray a = LoadMotionArray(dir.File("a.npy"));
  const std::string t_error =
      ErrorOf([&] { CheckSameLayout(a, LoadMotionArray(dir.File("b.npy"))); });
  EXPECT_NE(t_error.find("T mismatch"), std::string::npos) << t_error;
  EXPECT_NE(t_error.find(dir.File("a.npy")), std::string::npos) << t_error;
  const std::string j_error =
      ErrorOf([&] { CheckSameLayout(a, LoadMotionArray(dir.File("c.npy"))); });
  EXPECT_NE(j_error.find("(2, 10, 22, 3)"), std::string::npos) << j_error;
}

TEST(ArraysTest, StatisticsRoundTripWithNumpyAndAreNeverOverwritten) {
  ScratchDir dir;
  Numpy(dir,
        "rs = np.random.RandomState(0)\nf = rs.randn(40, 6)\nnp.save(d + 'f.npy', f)\n"
        "np.savez_compressed(d + 'ref.npz', mu=f.mean(0), sigma=np.cov(f, rowvar=False))\n");
  const GaussianStats from_features = LoadGaussianStats(dir.File("f.npy"));
  const GaussianStats from_numpy = LoadGaussianStats(dir.File("ref.npz"));
  EXPECT_EQ(from_features.count, 40);
  EXPECT_EQ(from_numpy.count, 0);
  EXPECT_LT((from_features.mu - from_numpy.mu).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((from_features.sigma - from_numpy.sigma).cwiseAbs().maxCoeff(), 1e-13);

  SaveGaussianStats(dir.File("ours.npz"), from_features);
  const std::string check = Numpy(dir,
                                  "a = np.load(d + 'ours.npz')\nb = np.load(d + 'ref.npz')\n"
                                  "print(np.abs(a['sigma'] - b['sigma']).max() < 1e-13, "
                                  "np.abs(a['mu'] - b['mu']).max() < 1e-14, a['sigma'].shape)\n");
  EXPECT_EQ(check, "True True (6, 6)\n");
  const auto before = std::filesystem::last_write_time(dir.File("ours.npz"));
  EXPECT_THROW(SaveGaussianStats(dir.File("ours.npz"), from_numpy), core::InputError);
  EXPECT_EQ(std::filesystem::last_write_time(dir.File("ours.npz")), before);
}

TEST(ArraysTest, StatisticsArchiveNeedsMuAndMatchingSigma) {
  ScratchDir dir;
  Numpy(dir,
        "np.savez(d + 'nomu.npz', sigma=np.eye(3))\n"
        "np.savez(d + 'bad.npz', mu=np.zeros(3), sigma=np.eye(4))\n");
  EXPECT_NE(ErrorOf([&] { LoadGaussianStats(dir.File("nomu.npz")); }).find("mu"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { LoadGaussianStats(dir.File("bad.npz")); }).find("(3, 3)"),
            std::string::npos);
}

TEST(ReportTest, MmdJsonNamesVariantAndFormula) {
  const RowMatrix x = testing::RandomRows(4, 6, 1), y = testing::RandomRows(4, 6, 2);
  MmdOptions options;
  options.variant = MmdVariant::kSagcn;
  const MmdResult result = ComputeMmd({x, 2}, {y, 2}, {}, {}, options);
  const nlohmann::ordered_json json = MmdJson(result, options);
  EXPECT_EQ(json["variant"], "sagcn");
  EXPECT_EQ(json["estimate"], "sqrt_unbiased_mmd2");
  EXPECT_EQ(json["n_real"], 4);
  EXPECT_EQ(json["bandwidths"].size(), 14u);
  EXPECT_DOUBLE_EQ(json["mmd_a"].get<double>(), result.mmd_a);
  MmdResult broken = result;
  broken.mmd_s = std::nan("");
  EXPECT_THROW(MmdJson(broken, options), std::logic_error);
}

TEST(FilesTest, MmdCommandInputsTakeTheActionToMotionFilesAsTheyAre) {
  MmdFiles files;
  files.real = files.generated = Fixture("a2m_humanact12_generated_joints.npy");
  files.real_labels = files.generated_labels = Fixture("a2m_humanact12_generated_labels.npy");
  files.num_classes = 12;
  const MmdResult result = MmdFromFiles(files, MmdOptions()).result;
  EXPECT_EQ(result.n_real, 20);
  EXPECT_EQ(result.frames, 60);
  EXPECT_EQ(result.dim, 72);
  EXPECT_NEAR(result.mmd_a, 0.0, 1e-15);  // A set against itself.
  ASSERT_EQ(result.classes.size(), 10u);  // Classes 0 and 10 do not occur.
  EXPECT_EQ(result.classes[0].label, 1);
  // The unbiased variant needs two sequences per class; class 2 has one.
  MmdOptions sagcn;
  sagcn.variant = MmdVariant::kSagcn;
  const std::string error = ErrorOf([&] { MmdFromFiles(files, sagcn); });
  EXPECT_NE(error.find("class 2 has 1"), std::string::npos) << error;
  files.num_classes = 11;
  EXPECT_NE(ErrorOf([&] { MmdFromFiles(files, MmdOptions()); }).find("label 11"),
            std::string::npos);
}

TEST(FilesTest, FidRefusesAnExistingStatsFileBeforeComputing) {
  ScratchDir dir;
  Numpy(dir,
        "rs = np.random.RandomState(1)\nnp.save(d + 'a.npy', rs.randn(30, 4))\n"
        "np.save(d + 'b.npy', rs.randn(30, 4) + 1.0)\nopen(d + 'taken.npz', 'w').write('x')\n");
  FidFiles files;
  files.real = dir.File("a.npy");
  files.generated = dir.File("b.npy");
  files.save_stats = dir.File("taken.npz");
  const std::string error = ErrorOf([&] { FidFromFiles(files, {}); });
  EXPECT_NE(error.find("never overwritten"), std::string::npos) << error;
  files.save_stats = dir.File("stats.npz");
  const FidRun run = FidFromFiles(files, {});
  EXPECT_GT(run.result.fid, 2.0);  // |shift|^2 = 4 in expectation.
  // The saved statistics reproduce the same FID.
  files.real = dir.File("stats.npz");
  files.save_stats.clear();
  EXPECT_NEAR(FidFromFiles(files, {}).result.fid, run.result.fid, 1e-12);
}

TEST(FilesTest, DiversityReadsFeaturesAndLabels) {
  ScratchDir dir;
  Numpy(dir,
        "rs = np.random.RandomState(2)\n"
        "np.save(d + 'f.npy', rs.randn(40, 3).astype(np.float32))\n"
        "np.save(d + 'l.npy', np.arange(40) % 4)\n");
  const DiversityResult result =
      DiversityFromFiles(dir.File("f.npy"), dir.File("l.npy"), DiversityOptions());
  EXPECT_EQ(result.n, 40);
  EXPECT_EQ(result.num_classes, 4);
  EXPECT_GT(result.diversity, 0.5);
}

TEST(ReportTest, TextAndJsonOfEveryCommandNameTheirConventions) {
  const RowMatrix x = testing::RandomRows(6, 4, 3), y = testing::RandomRows(6, 4, 4);
  MmdOptions options;
  const std::vector<int64_t> labels = {0, 1, 0, 1, 0, 1};
  const MmdResult mmd = ComputeMmd({x, 2}, {y, 2}, labels, labels, options);
  const std::string text = MmdText(mmd, options);
  EXPECT_NE(text.find("variant dsag: biased_mmd2"), std::string::npos) << text;
  EXPECT_NE(text.find("classes pooled"), std::string::npos) << text;
  EXPECT_EQ(MmdJson(mmd, options)["classes"].size(), 2u);

  const GaussianStats a = ComputeGaussianStats(x, "x"), b = ComputeGaussianStats(y, "y");
  const FrechetResult fid = FrechetDistance(a, b, {});
  const nlohmann::ordered_json fid_json = FrechetJson(fid, a, b);
  EXPECT_DOUBLE_EQ(fid_json["fid"].get<double>(), fid.fid);
  EXPECT_EQ(fid_json["route"], "symmetric_eigen");
  EXPECT_NE(FrechetText(fid, a, b).find("FID"), std::string::npos);

  DiversityOptions diversity;
  diversity.diversity_pairs = 10;
  diversity.multimodality_pairs = 3;
  const DiversityResult div = ComputeDiversity(x, labels, diversity);
  EXPECT_EQ(DiversityJson(div, diversity)["rng"], "numpy_legacy_randomstate");
  EXPECT_NE(DiversityText(div, diversity).find("seed 0"), std::string::npos);
}

}  // namespace
}  // namespace dsag::metrics

namespace dsag::metrics {
namespace {

core::Sequence Ramp(const std::string& name, int frames, int actors, int J) {
  core::Sequence q;
  q.name = name;
  q.num_frames = frames;
  for (int p = 0; p < actors; ++p) {
    core::ActorMotion a;
    for (int t = 0; t < frames; ++t)
      for (int k = 0; k < J * 3; ++k) a.joints.push_back(static_cast<float>(100 * p + t));
    q.actors.push_back(a);
  }
  return q;
}

TEST(SequencesToArrayTest, PadsWithTheLastFrameAndDuplicatesSingleActors) {
  const auto m = MotionArrayFromSequences({Ramp("a", 3, 1, 2), Ramp("b", 5, 2, 2)}, 2, 4, 2,
                                          LengthPolicy::kPadLast, "test");
  ASSERT_EQ(m.n, 2);
  ASSERT_EQ(m.frames, 4);
  ASSERT_EQ(m.dim, 12);
  // Sequence a: frames 0,1,2,2 in both actor slots.
  EXPECT_EQ(m.values[(0 * 4 + 3) * 12 + 0], 2.0);
  EXPECT_EQ(m.values[(0 * 4 + 3) * 12 + 6], 2.0);
  // Sequence b: cut after 4 frames; actor 2 in slot 2.
  EXPECT_EQ(m.values[(1 * 4 + 3) * 12 + 0], 3.0);
  EXPECT_EQ(m.values[(1 * 4 + 3) * 12 + 6], 103.0);
}

TEST(SequencesToArrayTest, ResamplesLinearlyToTheProtocolLength) {
  const auto m =
      MotionArrayFromSequences({Ramp("a", 3, 1, 1)}, 1, 5, 1, LengthPolicy::kResample, "test");
  ASSERT_EQ(m.dim, 3);
  // A ramp 0,1,2 resampled to 5 frames stays a ramp from ~0 to ~2.
  for (int t = 1; t < 5; ++t) EXPECT_GE(m.values[t * 3], m.values[(t - 1) * 3]);
  EXPECT_NEAR(m.values[0], 0.0, 0.3);
  EXPECT_NEAR(m.values[4 * 3], 2.0, 0.3);
}

TEST(SequencesToArrayTest, WrongJointCountIsAnInputErrorNamingTheSequence) {
  try {
    MotionArrayFromSequences({Ramp("S001", 3, 1, 2)}, 3, 4, 1, LengthPolicy::kPadLast, "x.h5");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("S001"), std::string::npos);
  }
}

}  // namespace
}  // namespace dsag::metrics
