// The ExPose adapter: the fixture written by NumPy (scripts/make_prep_fixtures.py),
// a round trip through the synth writer, and every kind of bad input.
#include "prep/expose_reader.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rotation.h"
#include "formats/npy.h"
#include "formats/zip.h"
#include "synth/expose_writer.h"
#include "synth/corpus.h"
#include "tests/synth/detections.h"
#include "tests/support/test_files.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using formats::NpyArray;
using formats::NpzArchive;

constexpr char kVideo[] = "S001C002P003R001A010";

std::string SourceDir() {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return root != nullptr ? root : ".";
}
std::string FixtureVideo() { return SourceDir() + "/tests/fixtures/expose/" + kVideo; }
std::string FixtureFile(int frame, int idx) {
  char name[96];
  std::snprintf(name, sizeof(name), "%s_frame_%06d.jpg_%03d", kVideo, frame, idx);
  return FixtureVideo() + "/" + name + "/" + name + "_params.npz";
}

using TempDir = dsag::testing::TempDir;

// The script's formulas.
std::vector<double> ExposeAa(int p, int t, int j) {
  return {0.02 * j - 0.5, 0.3 * std::sin(j + t), 0.1 * (p + 1)};
}
std::vector<double> ExposeJoint(int p, int j) {
  return {0.01 * (j - 27), 0.02 * ((j % 11) - 5), 0.001 * j + 0.1 * p};
}
int Smplx(int k) { return k < 22 ? k : k + 3; }

NpzArchive Load(const std::string& path) {
  formats::NpzReadOptions o;
  o.skip_object_arrays = true;
  return formats::ReadNpz(path, o);
}

std::vector<uint8_t> Bytes(const NpzArchive& archive) {
  return formats::SerializeNpz(archive, /*compressed=*/true);
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  fs::create_directories(fs::path(path).parent_path());
  formats::WriteFileAtomic(path, bytes.data(), bytes.size());
}

Detection Parse(const std::vector<uint8_t>& bytes, const ExposeReadOptions& o = {}) {
  return ParseExposeParams(bytes.data(), bytes.size(), "test.npz", o);
}

// The field of the InputError that parsing `bytes` throws ("<none>" if none).
std::string FailingField(const std::vector<uint8_t>& bytes, std::string* message = nullptr) {
  try {
    Parse(bytes);
  } catch (const core::InputError& e) {
    if (message != nullptr) *message = e.what();
    return e.field();
  }
  return "<none>";
}

// Box of the 52 joints (root + relative) in a camera.
std::array<double, 4> Box(const Detection& d, const CameraIntrinsics& cam) {
  double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
  for (int j = 0; j < 52; ++j) {
    double q[3];
    for (int k = 0; k < 3; ++k) q[k] = d.root[k] + d.joints[3 * j + k];
    const double px[2] = {cam.focal_px * q[0] / q[2] + 0.5 * cam.image_width,
                          cam.focal_px * q[1] / q[2] + 0.5 * cam.image_height};
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], px[k]);
      hi[k] = std::max(hi[k], px[k]);
    }
  }
  return {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[0] - lo[0], hi[1] - lo[1]};
}

double MaxRotationDiff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

TEST(ExposeFixtureTest, ValuesEqualTheScriptsFormulas) {
  const ExposeReadOptions options;
  const VideoObservations v = ReadExposeVideo(FixtureVideo(), kVideo, options);
  EXPECT_EQ(v.video, kVideo);
  EXPECT_EQ(v.files, 4);
  EXPECT_TRUE(v.problems.empty()) << v.problems[0].detail;
  EXPECT_EQ(v.num_frames, 3);
  ASSERT_EQ(v.detections.size(), 4u);
  const int frames[4] = {0, 1, 1, 2}, people[4] = {0, 0, 1, 0};
  for (int i = 0; i < 4; ++i) {
    const Detection& d = v.detections[i];
    const int t = frames[i], p = people[i];
    SCOPED_TRACE("detection " + std::to_string(i));
    EXPECT_EQ(d.frame, t);
    EXPECT_TRUE(d.has_fingers);
    EXPECT_EQ(d.source_track, -1);
    EXPECT_EQ(d.source, FixtureFile(t, i));
    ASSERT_EQ(d.rotations.size(), 52u * 9);
    ASSERT_EQ(d.joints.size(), 52u * 3);
    for (int k = 0; k < 52; ++k) {
      const std::vector<double> aa = ExposeAa(p, t, Smplx(k));
      double R[9];
      core::AngleAxisToRotationMatrix(aa.data(), R);
      for (int e = 0; e < 9; ++e) EXPECT_NEAR(d.rotations[9 * k + e], R[e], 1e-6) << k;
      const std::vector<double> a = ExposeJoint(p, Smplx(k)), o = ExposeJoint(p, 0);
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(d.joints[3 * k + c],
                    static_cast<double>(static_cast<float>(a[c])) -
                        static_cast<double>(static_cast<float>(o[c])),
                    1e-12);
    }
    // Root: pelvis in ExPose's camera, moved to the real one.
    const std::vector<double> j0 = ExposeJoint(p, 0);
    const double px = static_cast<float>(j0[0]) + (0.05 + 0.4 * p);
    const double py = static_cast<float>(j0[1]) + (0.2 - 0.01 * t);
    const double pz = static_cast<float>(j0[2]) + (14.0 + 0.5 * t);
    const double cx = static_cast<float>(900 + 200 * p + 10 * t);
    const double cy = static_cast<float>(500 + 5 * t);
    EXPECT_NEAR(d.root[0], px + (cx - 960.0) * pz / 5000.0, 1e-12);
    EXPECT_NEAR(d.root[1], py + (cy - 540.0) * pz / 5000.0, 1e-12);
    EXPECT_NEAR(d.root[2], pz * 1050.0 / 5000.0, 1e-12);
    const std::array<double, 4> box = Box(d, options.camera);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(d.box[k], box[k], 1e-9);
    EXPECT_GT(d.box[2], 1.0);
    for (int b = 0; b < 10; ++b)
      EXPECT_NEAR(d.betas[b], static_cast<float>(0.1 * b - 0.3 * p), 1e-7);
  }
}

TEST(ExposeFixtureTest, OtherCameraMovesTheRootAsDocumented) {
  ExposeReadOptions options;
  options.camera.focal_px = 500.0;
  options.camera.image_width = 640;
  options.camera.image_height = 480;
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(FixtureFile(0, 0));
  const Detection d = Parse(bytes, options);
  const double pz = static_cast<float>(ExposeJoint(0, 0)[2]) + 14.0;
  EXPECT_NEAR(d.root[2], pz * 500.0 / 5000.0, 1e-12);
  const double px = static_cast<float>(ExposeJoint(0, 0)[0]) + 0.05;
  EXPECT_NEAR(d.root[0], px + (900.0 - 320.0) * pz / 5000.0, 1e-12);
}

TEST(ExposeParamsTest, LeadingBatchAxisOfOneIsDropped) {
  const NpzArchive plain = Load(FixtureFile(1, 2));
  NpzArchive batched;
  for (const auto& [key, a] : plain) {
    NpyArray b = a;
    b.shape.insert(b.shape.begin(), 1);
    batched[key] = b;
  }
  const Detection x = Parse(Bytes(plain)), y = Parse(Bytes(batched));
  EXPECT_EQ(x.rotations, y.rotations);
  EXPECT_EQ(x.joints, y.joints);
  EXPECT_EQ(x.root, y.root);
  EXPECT_EQ(x.box, y.box);
  EXPECT_EQ(x.betas, y.betas);
}

TEST(ExposeParamsTest, WithoutFullPoseThePartsGiveTheSameRotations) {
  NpzArchive a = Load(FixtureFile(1, 1));
  const Detection full = Parse(Bytes(a));
  a.erase("full_pose");
  const Detection parts = Parse(Bytes(a));
  EXPECT_LT(MaxRotationDiff(full.rotations, parts.rotations), 1e-15);
  // And the parts are really read: a changed body_pose changes joint 5.
  NpyArray& body = a["body_pose"];
  std::vector<float> m = body.ToFloat();
  const float flip[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};  // 180 degrees about x.
  std::copy(flip, flip + 9, m.begin() + 9 * 4);         // body_pose row 4 = joint 5.
  body = NpyArray::FromFloat(body.shape, m);
  const Detection changed = Parse(Bytes(a));
  for (int e = 0; e < 9; ++e) EXPECT_NEAR(changed.rotations[9 * 5 + e], flip[e], 1e-7);
}

TEST(ExposeParamsTest, NearlyOrthonormalRotationsAreProjected) {
  NpzArchive a = Load(FixtureFile(0, 0));
  std::vector<float> m = a["full_pose"].ToFloat();
  for (int e = 0; e < 9; ++e) m[9 * 7 + e] *= 1.001f;  // 0.2% scale: within 1e-2.
  a["full_pose"] = NpyArray::FromFloat({55, 3, 3}, m);
  const Detection d = Parse(Bytes(a));
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = d.rotations[9 * 7 + 3 * r + c];
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
}

TEST(ExposeParamsTest, TruncatedArchiveThrowsInputError) {
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(FixtureFile(0, 0));
  for (size_t keep : {size_t{0}, size_t{30}, bytes.size() / 2, bytes.size() - 1}) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + keep);
    EXPECT_NE(FailingField(cut), "<none>") << keep;
  }
}

TEST(ExposeParamsTest, CorruptZipThrowsInputError) {
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(FixtureFile(0, 0));
  // The end-of-central-directory record smashed.
  std::vector<uint8_t> a = bytes;
  for (size_t i = a.size() - 22; i < a.size(); ++i) a[i] = 0xAB;
  EXPECT_NE(FailingField(a), "<none>");
  // The deflated bytes of full_pose damaged: CRC or inflate fails.
  const formats::ZipReader zip(bytes.data(), bytes.size(), "fixture");
  const formats::ZipEntry* e = zip.Find("full_pose.npy");
  ASSERT_NE(e, nullptr);
  std::vector<uint8_t> b = bytes;
  for (size_t i = 0; i < 16; ++i) b[e->data_offset + e->compressed_size / 2 + i] ^= 0x5A;
  std::string message;
  EXPECT_NE(FailingField(b, &message), "<none>");
  EXPECT_NE(message.find("test.npz"), std::string::npos) << message;
}

TEST(ExposeParamsTest, MissingKeyNamesTheKey) {
  for (const char* key : {"transl", "joints", "center", "focal_length_in_px"}) {
    NpzArchive a = Load(FixtureFile(0, 0));
    a.erase(key);
    std::string message;
    EXPECT_EQ(FailingField(Bytes(a), &message), key);
    EXPECT_NE(message.find("missing key"), std::string::npos) << message;
  }
  // Without full_pose, each part is required.
  NpzArchive a = Load(FixtureFile(0, 0));
  a.erase("full_pose");
  a.erase("left_hand_pose");
  EXPECT_EQ(FailingField(Bytes(a)), "left_hand_pose");
}

TEST(ExposeParamsTest, WrongShapeNamesKeyExpectedAndFound) {
  NpzArchive a = Load(FixtureFile(0, 0));
  a["joints"] = NpyArray::FromFloat({127, 2}, std::vector<float>(254, 0.0f));
  std::string message;
  EXPECT_EQ(FailingField(Bytes(a), &message), "joints");
  EXPECT_NE(message.find("(127, 2)"), std::string::npos) << message;
  NpzArchive b = Load(FixtureFile(0, 0));
  b["full_pose"] = NpyArray::FromFloat({54, 3, 3}, std::vector<float>(54 * 9, 0.0f));
  EXPECT_EQ(FailingField(Bytes(b), &message), "full_pose");
  EXPECT_NE(message.find("expected shape (55, 3, 3), found (54, 3, 3)"), std::string::npos)
      << message;
  NpzArchive c = Load(FixtureFile(0, 0));
  c["joints"] = NpyArray::FromFloat({40, 3}, std::vector<float>(120, 0.0f));  // < 55 rows.
  EXPECT_EQ(FailingField(Bytes(c)), "joints");
  NpzArchive d = Load(FixtureFile(0, 0));
  d["transl"] = NpyArray::FromStrings({3}, {"a", "b", "c"});
  EXPECT_EQ(FailingField(Bytes(d)), "transl");
}

TEST(ExposeParamsTest, NanRotationThrowsNamingFullPose) {
  NpzArchive a = Load(FixtureFile(0, 0));
  std::vector<float> m = a["full_pose"].ToFloat();
  m[9 * 5 + 4] = std::nanf("");
  a["full_pose"] = NpyArray::FromFloat({55, 3, 3}, m);
  std::string message;
  EXPECT_EQ(FailingField(Bytes(a), &message), "full_pose");
  EXPECT_NE(message.find("finite"), std::string::npos) << message;
}

TEST(ExposeParamsTest, NonOrthonormalRotationThrowsSayingWhatWasFound) {
  NpzArchive a = Load(FixtureFile(0, 0));
  std::vector<float> m = a["full_pose"].ToFloat();
  for (int e = 0; e < 9; ++e) m[9 * 3 + e] *= 1.1f;
  a["full_pose"] = NpyArray::FromFloat({55, 3, 3}, m);
  std::string message;
  EXPECT_EQ(FailingField(Bytes(a), &message), "full_pose");
  EXPECT_NE(message.find("row 3 is not a rotation"), std::string::npos) << message;
  // A reflection is orthonormal but has det -1.
  NpzArchive b = Load(FixtureFile(0, 0));
  std::vector<float> r = b["full_pose"].ToFloat();
  for (int e = 0; e < 3; ++e) r[9 * 30 + e] = -r[9 * 30 + e];
  b["full_pose"] = NpyArray::FromFloat({55, 3, 3}, r);
  EXPECT_EQ(FailingField(Bytes(b), &message), "full_pose");
  EXPECT_NE(message.find("det = -1"), std::string::npos) << message;
  // The jaw (row 22) is not read: garbage there is ignored.
  NpzArchive c = Load(FixtureFile(0, 0));
  std::vector<float> j = c["full_pose"].ToFloat();
  for (int e = 0; e < 9; ++e) j[9 * 22 + e] = 7.0f;
  c["full_pose"] = NpyArray::FromFloat({55, 3, 3}, j);
  EXPECT_EQ(FailingField(Bytes(c)), "<none>");
}

TEST(ExposeParamsTest, PelvisBehindTheCameraThrows) {
  NpzArchive a = Load(FixtureFile(0, 0));
  a["transl"] = NpyArray::FromDouble({3}, {0.0, 0.0, -2.0});
  EXPECT_EQ(FailingField(Bytes(a)), "transl");
  NpzArchive b = Load(FixtureFile(0, 0));
  b["focal_length_in_px"] = NpyArray::FromDouble({}, {0.0});
  EXPECT_EQ(FailingField(Bytes(b)), "focal_length_in_px");
}

TEST(ExposeVideoTest, BadFilesBecomeProblemsAndTheRestIsRead) {
  TempDir dir;
  const std::string v = dir.path() + "/vid";
  auto put = [&](const std::string& image, int idx, const std::vector<uint8_t>& bytes) {
    char n[160];
    std::snprintf(n, sizeof(n), "%s_%03d", image.c_str(), idx);
    WriteBytes(v + "/" + n + "/" + n + "_params.npz", bytes);
    return std::string(n) + "/" + n + "_params.npz";
  };
  const std::vector<uint8_t> good = formats::ReadFileBytes(FixtureFile(0, 0));
  NpzArchive missing = Load(FixtureFile(0, 0));
  missing.erase("transl");
  NpzArchive shape = Load(FixtureFile(0, 0));
  shape["center"] = NpyArray::FromFloat({3}, {1, 2, 3});
  NpzArchive rot = Load(FixtureFile(0, 0));
  std::vector<float> m = rot["full_pose"].ToFloat();
  m[0] = std::nanf("");
  rot["full_pose"] = NpyArray::FromFloat({55, 3, 3}, m);
  put("vid_frame_000000.jpg", 0, good);
  const std::string f1 = put("vid_frame_000001.jpg", 1, Bytes(missing));
  const std::string f2 = put("vid_frame_000002.jpg", 2, Bytes(shape));
  const std::string f3 = put("vid_frame_000003.jpg", 3, Bytes(rot));
  const std::string f4 = put("vid_frame_000004.jpg", 4, {good.begin(), good.begin() + 100});
  put("vid_frame_000005.jpg", 5, good);
  const VideoObservations obs = ReadExposeVideo(v, "vid", ExposeReadOptions());
  EXPECT_EQ(obs.files, 6);
  ASSERT_EQ(obs.detections.size(), 2u);
  EXPECT_EQ(obs.detections[0].frame, 0);
  EXPECT_EQ(obs.detections[1].frame, 5);
  EXPECT_EQ(obs.num_frames, 6);
  ASSERT_EQ(obs.problems.size(), 4u);
  const std::string items[4] = {f1, f2, f3, f4};
  const char* reasons[4] = {"missing_key", "bad_shape", "bad_rotation", "bad_file"};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(obs.problems[i].item, items[i]);
    EXPECT_EQ(obs.problems[i].reason, reasons[i]) << obs.problems[i].detail;
    EXPECT_NE(obs.problems[i].detail.find(items[i]), std::string::npos) << obs.problems[i].detail;
  }
}

TEST(ExposeVideoTest, EmptyOrMissingFolderThrows) {
  TempDir dir;
  EXPECT_THROW(ReadExposeVideo(dir.path(), "empty", ExposeReadOptions()), core::InputError);
  fs::create_directories(dir.path() + "/sub");
  WriteBytes(dir.path() + "/sub/readme.txt", {'x'});
  try {
    ReadExposeVideo(dir.path(), "empty", ExposeReadOptions());
    ADD_FAILURE() << "no throw";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.source(), dir.path());
    EXPECT_NE(std::string(e.what()).find("no ExPose *_params.npz"), std::string::npos);
  }
  EXPECT_THROW(ReadExposeVideo(dir.path() + "/absent", "x", ExposeReadOptions()), core::InputError);
  EXPECT_THROW(ReadExposeVideo(dir.path() + "/sub/readme.txt", "x", ExposeReadOptions()),
               core::InputError);
}

TEST(ExposeVideoTest, SecondImageForAFrameIsADuplicateAndLeftOut) {
  TempDir dir;
  const std::vector<uint8_t> good = formats::ReadFileBytes(FixtureFile(0, 0));
  WriteBytes(dir.path() + "/a_frame_000001.jpg_000/a_frame_000001.jpg_000_params.npz", good);
  WriteBytes(dir.path() + "/a_frame_000001.jpg_001/a_frame_000001.jpg_001_params.npz", good);
  WriteBytes(dir.path() + "/a_frame_1.png_002/a_frame_1.png_002_params.npz", good);
  WriteBytes(dir.path() + "/a_frame_000002.jpg_003/a_frame_000002.jpg_003_params.npz", good);
  const VideoObservations obs = ReadExposeVideo(dir.path(), "a", ExposeReadOptions());
  ASSERT_EQ(obs.detections.size(), 3u);  // Two people in frame 1, one in frame 2.
  EXPECT_EQ(obs.detections[0].frame, 1);
  EXPECT_EQ(obs.detections[1].frame, 1);
  EXPECT_EQ(obs.detections[2].frame, 2);
  ASSERT_EQ(obs.problems.size(), 1u);
  EXPECT_EQ(obs.problems[0].reason, "duplicate_frame");
  EXPECT_EQ(obs.problems[0].item, "a_frame_1.png_002/a_frame_1.png_002_params.npz");
  EXPECT_NE(obs.problems[0].detail.find("a_frame_000001.jpg"), std::string::npos);
}

TEST(ExposeVideoTest, NameWithoutDigitsOrBeforeTheFirstFrameIsABadFrameName) {
  TempDir dir;
  const std::vector<uint8_t> good = formats::ReadFileBytes(FixtureFile(0, 0));
  WriteBytes(dir.path() + "/frame.jpg_000/frame.jpg_000_params.npz", good);
  WriteBytes(dir.path() + "/img_0000.jpg_001/img_0000.jpg_001_params.npz", good);
  WriteBytes(dir.path() + "/img_0001.jpg_002/img_0001.jpg_002_params.npz", good);
  WriteBytes(dir.path() + "/img_0003.jpg_003/img_0003.jpg_003_params.npz", good);
  ExposeReadOptions options;
  options.first_frame_number = 1;  // img_0001 is frame 0, img_0000 is before the video.
  const VideoObservations obs = ReadExposeVideo(dir.path(), "img", options);
  ASSERT_EQ(obs.detections.size(), 2u);
  EXPECT_EQ(obs.detections[0].frame, 0);
  EXPECT_EQ(obs.detections[1].frame, 2);
  EXPECT_EQ(obs.num_frames, 3);
  ASSERT_EQ(obs.problems.size(), 2u);
  for (const ObservationProblem& p : obs.problems) EXPECT_EQ(p.reason, "bad_frame_name");
  EXPECT_EQ(obs.problems[0].item, "frame.jpg_000/frame.jpg_000_params.npz");
  EXPECT_EQ(obs.problems[1].item, "img_0000.jpg_001/img_0000.jpg_001_params.npz");
}

TEST(ExposeVideoTest, FilesDirectlyInTheFolderAreReadAndDigitsInTheExtensionIgnored) {
  TempDir dir;
  const std::vector<uint8_t> good = formats::ReadFileBytes(FixtureFile(0, 0));
  WriteBytes(dir.path() + "/x_7.jp2_000_params.npz", good);
  WriteBytes(dir.path() + "/x_3.jp2_params.npz", good);  // No detection index.
  const VideoObservations obs = ReadExposeVideo(dir.path(), "x", ExposeReadOptions());
  ASSERT_EQ(obs.detections.size(), 2u);
  EXPECT_EQ(obs.detections[0].frame, 3);
  EXPECT_EQ(obs.detections[1].frame, 7);
  EXPECT_TRUE(obs.problems.empty());
}

TEST(ExposeRoundTripTest, SynthWriterOutputReadsBackToTheTruthOfEveryDetection) {
  const synth::SynthSequence s = TwoPersonSequence();
  const synth::SynthObservation& obs = s.observation;
  ASSERT_GT(obs.people.size(), 1u);
  TempDir dir;
  synth::WriteExposeVideo(dir.path(), s.row.name, obs, synth::ExposeWriterOptions());
  ExposeReadOptions options;
  options.camera.focal_px = obs.camera.focal_px;
  options.camera.image_width = obs.camera.image_width;
  options.camera.image_height = obs.camera.image_height;
  const VideoObservations v = ReadExposeVideo(dir.path(), s.row.name, options);
  EXPECT_TRUE(v.problems.empty());
  EXPECT_EQ(v.files, static_cast<int64_t>(obs.detections.size()));
  ASSERT_EQ(v.detections.size(), obs.detections.size());
  double worst_rot = 0, worst_root = 0, worst_joint = 0, worst_box = 0;
  for (size_t i = 0; i < obs.detections.size(); ++i) {
    const synth::SynthDetection& t = obs.detections[i];
    const Detection& d = v.detections[i];
    ASSERT_EQ(d.frame, t.frame) << i;
    for (int k = 0; k < 52; ++k) {
      for (int e = 0; e < 9; ++e)
        worst_rot =
            std::max(worst_rot, std::abs(d.rotations[9 * k + e] - t.rotations[9 * Smplx(k) + e]));
      for (int c = 0; c < 3; ++c)
        worst_joint = std::max(worst_joint, std::abs(d.joints[3 * k + c] -
                                                     (t.joints[3 * Smplx(k) + c] - t.joints[c])));
    }
    for (int c = 0; c < 3; ++c)
      worst_root = std::max(worst_root, std::abs(d.root[c] - t.transl[c]));
    // The box of the truth's 52 joints in the real camera.
    double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
    for (int k = 0; k < 52; ++k) {
      double q[3];
      for (int c = 0; c < 3; ++c) q[c] = t.transl[c] + t.joints[3 * Smplx(k) + c];
      const std::array<double, 2> px = ProjectToImage(obs.camera, q);
      for (int c = 0; c < 2; ++c) {
        lo[c] = std::min(lo[c], px[c]);
        hi[c] = std::max(hi[c], px[c]);
      }
    }
    const double box[4] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[0] - lo[0],
                           hi[1] - lo[1]};
    for (int c = 0; c < 4; ++c) worst_box = std::max(worst_box, std::abs(d.box[c] - box[c]));
  }
  EXPECT_LT(worst_rot, 1e-6);    // float32 matrices, projected.
  EXPECT_LT(worst_joint, 1e-6);  // float32 joints.
  EXPECT_LT(worst_root, 1e-5);   // float32 bbox centre in the conversion.
  EXPECT_LT(worst_box, 1e-2);    // Pixels.
}

TEST(ExposeRoundTripTest, SameResultWithOneThread) {
  const synth::SynthSequence s = TwoPersonSequence();
  TempDir dir;
  synth::WriteExposeVideo(dir.path(), s.row.name, s.observation, synth::ExposeWriterOptions());
  const VideoObservations a = ReadExposeVideo(dir.path(), s.row.name, ExposeReadOptions());
  VideoObservations b;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    b = ReadExposeVideo(dir.path(), s.row.name, ExposeReadOptions());
  }
  ASSERT_EQ(a.detections.size(), b.detections.size());
  for (size_t i = 0; i < a.detections.size(); ++i) {
    EXPECT_EQ(a.detections[i].source, b.detections[i].source);
    EXPECT_EQ(a.detections[i].rotations, b.detections[i].rotations);
    EXPECT_EQ(a.detections[i].root, b.detections[i].root);
  }
}

TEST(ExposeOptionsTest, CheckNamesTheBadOption) {
  ExposeReadOptions o;
  EXPECT_EQ(o.Check(), "");
  o.orthonormal_tolerance = 0;
  EXPECT_NE(o.Check().find("orthonormal_tolerance"), std::string::npos);
  o = ExposeReadOptions();
  o.first_frame_number = -1;
  EXPECT_NE(o.Check().find("first_frame_number"), std::string::npos);
  o = ExposeReadOptions();
  o.camera.focal_px = -1;
  EXPECT_NE(o.Check().find("focal_px"), std::string::npos);
  EXPECT_THROW(ReadExposeVideo(FixtureVideo(), "x", o), core::UsageError);
  CameraIntrinsics c;
  EXPECT_EQ(c.Check(), "");
  c.image_height = 0;
  EXPECT_NE(c.Check().find("image_height"), std::string::npos);
}

}  // namespace
}  // namespace dsag::prep
