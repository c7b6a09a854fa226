// The VIBE adapter: the fixtures written by joblib (scripts/make_prep_fixtures.py),
// a round trip through the synth writer, and every kind of bad input.
#include "prep/vibe_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"
#include "formats/npy.h"
#include "formats/pickle_reader.h"
#include "formats/pickle_writer.h"
#include "synth/corpus.h"
#include "synth/landmarks.h"
#include "synth/vibe_writer.h"
#include "tests/synth/detections.h"
#include "tests/support/test_files.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using formats::NpyArray;
using formats::PickleValue;

std::string SourceDir() {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return root != nullptr ? root : ".";
}
std::string Fixture(const char* name) { return SourceDir() + "/tests/fixtures/vibe/" + name; }

using TempDir = dsag::testing::TempDir;

// The script's formulas.
std::vector<double> VibeAa(int k, int i, int j) {
  return {0.03 * j - 0.4, 0.2 * std::cos(j + i), 0.05 * k};
}
std::vector<double> VibeJoint(int k, int i, int r) {
  return {0.01 * r - 0.2 + 0.05 * i, 0.02 * (r % 7) - 0.1, 0.003 * r + 0.01 * k};
}
double F32(double x) { return static_cast<float>(x); }

void CheckFixture(const std::string& path) {
  SCOPED_TRACE(path);
  const VibeReadOptions options;
  const VideoObservations v = ReadVibeVideo(path, "vid", options);
  EXPECT_EQ(v.video, "vid");
  EXPECT_EQ(v.files, 1);
  EXPECT_TRUE(v.problems.empty());
  EXPECT_EQ(v.num_frames, 5);
  // (frame, track, row in the track), sorted by frame then track id.
  const int want[7][3] = {{0, 1, 0}, {1, 1, 1}, {1, 3, 0}, {2, 1, 2},
                          {2, 3, 1}, {3, 1, 3}, {4, 3, 2}};
  ASSERT_EQ(v.detections.size(), 7u);
  for (int n = 0; n < 7; ++n) {
    const Detection& d = v.detections[n];
    const int k = want[n][1], i = want[n][2];
    SCOPED_TRACE("detection " + std::to_string(n));
    EXPECT_EQ(d.frame, want[n][0]);
    EXPECT_EQ(d.source_track, k);
    EXPECT_FALSE(d.has_fingers);
    EXPECT_TRUE(d.joints.empty());
    EXPECT_EQ(d.source, path);
    ASSERT_EQ(d.rotations.size(), 52u * 9);
    for (int j = 0; j < 52; ++j) {
      double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
      if (j < 22) {
        const std::vector<double> aa = VibeAa(k, i, j);
        const double a32[3] = {F32(aa[0]), F32(aa[1]), F32(aa[2])};
        core::AngleAxisToRotationMatrix(a32, R);
      }
      for (int e = 0; e < 9; ++e) EXPECT_NEAR(d.rotations[9 * j + e], R[e], 1e-12) << j;
    }
    const double sx = 0.4 + 0.02 * i + 0.05 * k;
    const std::vector<double> pelvis = VibeJoint(k, i, 8);  // SPIN row 8, OP MidHip.
    EXPECT_NEAR(d.root[0], F32(pelvis[0]) + (0.1 * i - 0.2), 1e-12);
    EXPECT_NEAR(d.root[1], F32(pelvis[1]) + (0.3 - 0.05 * k), 1e-12);
    EXPECT_NEAR(d.root[2], 2 * 1050.0 / (sx * 1920), 1e-12);
    const double box[4] = {800.0 + 10 * i + 50 * k, 540.0 - 5 * i, 300.0 + k, 300.0 + k};
    for (int c = 0; c < 4; ++c) EXPECT_EQ(d.box[c], box[c]);
    for (int b = 0; b < 10; ++b) EXPECT_NEAR(d.betas[b], F32(0.01 * b + 0.1 * k - 0.02 * i), 1e-12);
    // The limb rows of the formula: each bone is (0.01 dr + ..): finite, positive.
    std::vector<double> spin(49 * 3);
    for (int r = 0; r < 49; ++r)
      for (int c = 0; c < 3; ++c) spin[3 * r + c] = F32(VibeJoint(k, i, r)[c]);
    EXPECT_DOUBLE_EQ(d.height_m, HeightFromSpinJoints(spin.data()));
    EXPECT_GT(d.height_m, 0.0);
  }
}

TEST(VibeFixtureTest, ValuesEqualTheScriptsFormulas) { CheckFixture(Fixture("vibe_output.pkl")); }

TEST(VibeFixtureTest, ZlibCompressedCopyReadsTheSame) {
  CheckFixture(Fixture("vibe_output_zlib3.pkl"));
}

TEST(VibeHeightTest, LimbLengthsOfTheTemplateGiveItsHeightWhateverThePose) {
  // SPIN rows 2..7, 9..14 placed at a bent pose of limbs scaled by 1.1.
  const double h = 1.70 * 1.1;
  const double scale = h / 1.70;
  // Template bone lengths: from the same estimate at a straight pose.
  std::vector<double> spin(49 * 3, 0.0);
  auto chain = [&](int a, int b, int c, double len1, double len2, double angle) {
    spin[3 * b] = spin[3 * a] + len1;
    spin[3 * c] = spin[3 * b] + len2 * std::cos(angle);
    spin[3 * c + 1] = spin[3 * b + 1] + len2 * std::sin(angle);
  };
  // Lengths are irrelevant to the check below except through their sum.
  chain(2, 3, 4, 0.3 * scale, 0.25 * scale, 0.0);
  chain(5, 6, 7, 0.3 * scale, 0.25 * scale, 0.0);
  chain(9, 10, 11, 0.4 * scale, 0.4 * scale, 0.0);
  chain(12, 13, 14, 0.4 * scale, 0.4 * scale, 0.0);
  const double straight = HeightFromSpinJoints(spin.data());
  chain(2, 3, 4, 0.3 * scale, 0.25 * scale, 1.2);
  chain(12, 13, 14, 0.4 * scale, 0.4 * scale, -0.7);
  EXPECT_NEAR(HeightFromSpinJoints(spin.data()), straight, 1e-12);
  // Doubling every bone doubles the height.
  for (double& x : spin) x *= 2;
  EXPECT_NEAR(HeightFromSpinJoints(spin.data()), 2 * straight, 1e-12);
  spin[3 * 4] = NAN;
  EXPECT_TRUE(std::isnan(HeightFromSpinJoints(spin.data())));
}

void CheckRoundTrip(const formats::JoblibWriteOptions& joblib) {
  const synth::SynthSequence s = TwoPersonSequence();
  const synth::SynthObservation& obs = s.observation;
  ASSERT_GT(obs.people.size(), 1u);
  TempDir dir;
  synth::VibeWriterOptions wo;
  wo.joblib = joblib;
  wo.min_track_frames = 1;           // Keep every detection...
  wo.new_track_after_gap = 1000000;  // ...in one track per person.
  wo.write_vertices = false;
  const std::string path = dir.path() + "/vibe_output.pkl";
  synth::WriteVibeVideo(path, obs, wo);
  VibeReadOptions options;
  options.camera.focal_px = obs.camera.focal_px;
  options.camera.image_width = obs.camera.image_width;
  options.camera.image_height = obs.camera.image_height;
  // The default pelvis row (8, "OP MidHip") holds SMPL's pelvis, in real
  // VIBE files and in the synth writer's.
  const VideoObservations v = ReadVibeVideo(path, s.row.name, options);
  EXPECT_TRUE(v.problems.empty());
  ASSERT_EQ(v.detections.size(), obs.detections.size());
  // Track ids as the writer gives them: people by first frame, then index.
  std::map<int, int> first_frame;
  for (const synth::SynthDetection& d : obs.detections) first_frame.emplace(d.person, d.frame);
  std::vector<std::pair<int, int>> order;
  for (const auto& [person, frame] : first_frame) order.push_back({frame, person});
  std::sort(order.begin(), order.end());
  std::map<std::pair<int, int>, const synth::SynthDetection*> truth;  // (frame, track id).
  for (const synth::SynthDetection& d : obs.detections) {
    const int id = 1 + static_cast<int>(std::find(order.begin(), order.end(),
                                                  std::make_pair(first_frame[d.person], d.person)) -
                                        order.begin());
    truth[{d.frame, id}] = &d;
  }
  double worst_rot = 0, worst_root = 0, worst_box = 0, worst_height = 0;
  int prev_frame = -1, prev_track = -1;
  for (const Detection& d : v.detections) {
    EXPECT_TRUE(d.frame > prev_frame || (d.frame == prev_frame && d.source_track > prev_track));
    prev_frame = d.frame;
    prev_track = d.source_track;
    const auto it = truth.find({d.frame, d.source_track});
    ASSERT_NE(it, truth.end()) << d.frame << " " << d.source_track;
    const synth::SynthDetection& t = *it->second;
    const synth::SynthPerson& person = obs.people[t.person];
    for (int j = 0; j < 52; ++j) {
      for (int e = 0; e < 9; ++e) {
        const double want = j < 22 ? t.rotations[9 * j + e] : (e % 4 == 0 ? 1.0 : 0.0);
        worst_rot = std::max(worst_rot, std::abs(d.rotations[9 * j + e] - want));
      }
    }
    for (int c = 0; c < 3; ++c)
      worst_root = std::max(worst_root, std::abs(d.root[c] - t.transl[c]));
    // The writer's box: the square around the projected SPIN joints, enlarged.
    const std::vector<float> spin = synth::SpinJoints(
        {t.joints.data(), t.global_rotations.data(), person.rest_offsets.data(), person.height_m});
    double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
    for (int r = 0; r < synth::kSpinJoints; ++r) {
      const double q[3] = {spin[3 * r] + t.transl[0], spin[3 * r + 1] + t.transl[1],
                           spin[3 * r + 2] + t.transl[2]};
      const auto px = ProjectToImage(obs.camera, q);
      for (int c = 0; c < 2; ++c) {
        lo[c] = std::min(lo[c], px[c]);
        hi[c] = std::max(hi[c], px[c]);
      }
    }
    const double side = wo.bbox_scale * std::max(hi[0] - lo[0], hi[1] - lo[1]);
    const double box[4] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), side, side};
    for (int c = 0; c < 4; ++c) worst_box = std::max(worst_box, std::abs(d.box[c] - box[c]));
    worst_height = std::max(worst_height, std::abs(d.height_m - person.height_m));
    for (int b = 0; b < 10; ++b) EXPECT_EQ(d.betas[b], person.betas[b]);
  }
  EXPECT_LT(worst_rot, 2e-6);     // float32 axis-angle.
  EXPECT_LT(worst_root, 1e-3);    // float32 joints3d: within 1 mm.
  EXPECT_LT(worst_box, 1e-6);     // float64 boxes.
  EXPECT_LT(worst_height, 1e-4);  // The synth skeleton is the template at the person's height.
}

TEST(VibeRoundTripTest, Joblib014OutputReadsBackToTheTruth) {
  CheckRoundTrip(formats::JoblibWriteOptions::Joblib014());
}

TEST(VibeRoundTripTest, Joblib12ZlibOutputReadsBackToTheTruth) {
  formats::JoblibWriteOptions o = formats::JoblibWriteOptions::Joblib12();
  o.compression = formats::JoblibCompression::kZlib;
  CheckRoundTrip(o);
}

// The fixture's value, as something the writer can write again with changes.
PickleValue FixtureValue() {
  return formats::ToPickleValue(formats::ReadJoblib(Fixture("vibe_output.pkl")));
}

// `dict` with `key` replaced by `value` (removed when value is null).
PickleValue With(const PickleValue& dict, const std::string& key, const PickleValue* value) {
  PickleValue out = PickleValue::Dict();
  for (size_t i = 0; i < dict.dict_size(); ++i) {
    const PickleValue& k = dict.dict_key(i);
    if (k.kind() == PickleValue::Kind::kString && k.string_value() == key) {
      if (value != nullptr) out.Set(k, *value);
    } else {
      out.Set(k, dict.dict_value(i));
    }
  }
  return out;
}

// The fixture with track 1's `key` replaced (or removed).
PickleValue WithTrack1(const std::string& key, const PickleValue* value) {
  const PickleValue root = FixtureValue();
  PickleValue out = PickleValue::Dict();
  for (size_t i = 0; i < root.dict_size(); ++i) {
    const PickleValue& track = root.dict_value(i);
    out.Set(root.dict_key(i), root.dict_key(i).int_value() == 1 ? With(track, key, value) : track);
  }
  return out;
}

VideoObservations ReadValue(const PickleValue& value, const TempDir& dir) {
  const std::string path = dir.path() + "/v.pkl";
  formats::WriteJoblib(path, value, formats::JoblibWriteOptions::Joblib12());
  return ReadVibeVideo(path, "v", VibeReadOptions());
}

// Reads `value`; expects track 1 to be one problem with `reason` and track 3's
// three detections to be read.
void ExpectTrack1Problem(const PickleValue& value, const std::string& reason,
                         const std::string& detail_part) {
  TempDir dir;
  const VideoObservations v = ReadValue(value, dir);
  ASSERT_EQ(v.problems.size(), 1u);
  EXPECT_EQ(v.problems[0].item, "track 1");
  EXPECT_EQ(v.problems[0].reason, reason) << v.problems[0].detail;
  EXPECT_NE(v.problems[0].detail.find(detail_part), std::string::npos) << v.problems[0].detail;
  ASSERT_EQ(v.detections.size(), 3u);
  for (const Detection& d : v.detections) EXPECT_EQ(d.source_track, 3);
  EXPECT_EQ(v.num_frames, 5);
}

TEST(VibeTrackProblemTest, MismatchedNIsABadShape) {
  const PickleValue betas =
      PickleValue::Array(NpyArray::FromFloat({3, 10}, std::vector<float>(30)));
  ExpectTrack1Problem(WithTrack1("betas", &betas), "bad_shape", "expected shape (4, 10)");
  const PickleValue frames = PickleValue::Array(NpyArray::FromInt64({5}, {0, 1, 2, 3, 4}));
  ExpectTrack1Problem(WithTrack1("frame_ids", &frames), "bad_shape", "found (5,)");
}

TEST(VibeTrackProblemTest, RepeatedFrameIdIsADuplicateFrame) {
  const PickleValue frames = PickleValue::Array(NpyArray::FromInt64({4}, {0, 1, 1, 3}));
  ExpectTrack1Problem(WithTrack1("frame_ids", &frames), "duplicate_frame", "frame 1");
}

TEST(VibeTrackProblemTest, MissingKeyIsNamed) {
  ExpectTrack1Problem(WithTrack1("orig_cam", nullptr), "missing_key", "'orig_cam'");
}

TEST(VibeTrackProblemTest, WrongShapeOrKindIsABadShape) {
  const PickleValue joints =
      PickleValue::Array(NpyArray::FromFloat({4, 24, 3}, std::vector<float>(4 * 24 * 3)));
  ExpectTrack1Problem(WithTrack1("joints3d", &joints), "bad_shape", "expected shape (4, 49, 3)");
  const PickleValue none = PickleValue::None();
  ExpectTrack1Problem(WithTrack1("pose", &none), "bad_shape", "found None");
  const PickleValue floats = PickleValue::Array(NpyArray::FromDouble({4}, {0, 1, 2, 3}));
  ExpectTrack1Problem(WithTrack1("frame_ids", &floats), "bad_shape", "expected integers");
}

TEST(VibeTrackProblemTest, NanPoseIsABadRotation) {
  std::vector<float> pose(4 * 72, 0.1f);
  pose[72 * 2 + 7] = std::nanf("");
  const PickleValue value = PickleValue::Array(NpyArray::FromFloat({4, 72}, pose));
  ExpectTrack1Problem(WithTrack1("pose", &value), "bad_rotation", "['pose']");
}

TEST(VibeTrackProblemTest, NegativeFrameIdOrScaleIsABadValue) {
  const PickleValue frames = PickleValue::Array(NpyArray::FromInt64({4}, {-1, 0, 1, 2}));
  ExpectTrack1Problem(WithTrack1("frame_ids", &frames), "bad_value", "found -1");
  const PickleValue cam =
      PickleValue::Array(NpyArray::FromDouble({4, 4}, std::vector<double>(16, 0.0)));
  ExpectTrack1Problem(WithTrack1("orig_cam", &cam), "bad_value", "positive scale");
}

void ExpectFileError(const std::string& path) {
  try {
    ReadVibeVideo(path, "v", VibeReadOptions());
    ADD_FAILURE() << "no throw for " << path;
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.source(), path) << e.what();
  }
}

TEST(VibeFileTest, CorruptOrTruncatedFileThrowsNamingIt) {
  TempDir dir;
  for (const char* name : {"vibe_output.pkl", "vibe_output_zlib3.pkl"}) {
    const std::vector<uint8_t> bytes = formats::ReadFileBytes(Fixture(name));
    const std::string cut = dir.path() + "/cut_" + name;
    formats::WriteFileAtomic(cut, bytes.data(), bytes.size() / 2);
    ExpectFileError(cut);
    std::vector<uint8_t> bad = bytes;
    for (size_t i = 0; i < 64 && i < bad.size(); ++i) bad[i] ^= 0xA5;
    const std::string corrupt = dir.path() + "/corrupt_" + name;
    formats::WriteFileAtomic(corrupt, bad.data(), bad.size());
    ExpectFileError(corrupt);
  }
  ExpectFileError(dir.path() + "/absent.pkl");
}

TEST(VibeFileTest, RootThatIsNotADictOfDictsThrows) {
  TempDir dir;
  const std::string path = dir.path() + "/v.pkl";
  PickleValue list = PickleValue::List();
  list.Append(PickleValue::Int(1));
  formats::WriteJoblib(path, list, formats::JoblibWriteOptions::Joblib12());
  ExpectFileError(path);
  PickleValue str_keys = PickleValue::Dict();
  str_keys.Set(PickleValue::String("track"), PickleValue::Dict());
  formats::WriteJoblib(path, str_keys, formats::JoblibWriteOptions::Joblib12());
  ExpectFileError(path);
  PickleValue not_dict = PickleValue::Dict();
  not_dict.Set(PickleValue::Int(1), PickleValue::List());
  formats::WriteJoblib(path, not_dict, formats::JoblibWriteOptions::Joblib12());
  ExpectFileError(path);
  // An empty dict is a video without tracks, not an error.
  formats::WriteJoblib(path, PickleValue::Dict(), formats::JoblibWriteOptions::Joblib12());
  const VideoObservations v = ReadVibeVideo(path, "v", VibeReadOptions());
  EXPECT_TRUE(v.detections.empty());
  EXPECT_EQ(v.num_frames, 0);
}

TEST(VibeOptionsTest, CheckNamesTheBadOption) {
  VibeReadOptions o;
  EXPECT_EQ(o.Check(), "");
  o.pelvis_row = 49;
  EXPECT_NE(o.Check().find("pelvis_row"), std::string::npos);
  EXPECT_THROW(ReadVibeVideo(Fixture("vibe_output.pkl"), "v", o), core::UsageError);
  o = VibeReadOptions();
  o.camera.image_width = 0;
  EXPECT_NE(o.Check().find("image_width"), std::string::npos);
}

}  // namespace
}  // namespace dsag::prep
