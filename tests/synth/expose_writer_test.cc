// ExPose's per-detection archives: names, members, shapes, dtypes and camera.
#include "synth/expose_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/npy.h"
#include "formats/zip.h"
#include "synth/landmarks.h"

namespace dsag::prep {
namespace {

using formats::DType;
using formats::NpyArray;

synth::SynthObservation Observe(synth::SynthMotion motion, int frames, const synth::SynthCorruptionOptions& o = {}) {
  for (const synth::SynthClass& c : synth::MakeSynthClasses(20)) {
    if (c.motion != motion) continue;
    synth::SynthPerformance p;
    p.num_frames = frames;
    const auto actors = synth::PerformSynthClass(c, p);
    synth::SynthCamera cam = synth::MakeSynthCamera(0.0, 3.5, 1.2, synth::SynthCameraOptions());
    return synth::ObserveSynthSequence(actors, cam, 30.0, o, 60.0, 17);
  }
  throw std::runtime_error("no such class");
}

struct Expected {
  const char* key;
  DType dtype;
  std::vector<int64_t> shape;
};

TEST(ExposeWriterTest, WritesExposesMembersInItsOrderWithItsShapesAndDtypes) {
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kFist, 10);
  const std::vector<uint8_t> bytes = synth::SerializeExposeParams(
      obs, obs.detections[3], "S001_frame_000001.jpg_003", synth::ExposeWriterOptions());
  const std::vector<Expected> expected = {
      {"fname", DType::kUnicode, {}},
      {"global_orient", DType::kFloat32, {1, 3, 3}},
      {"body_pose", DType::kFloat32, {21, 3, 3}},
      {"left_hand_pose", DType::kFloat32, {15, 3, 3}},
      {"right_hand_pose", DType::kFloat32, {15, 3, 3}},
      {"jaw_pose", DType::kFloat32, {1, 3, 3}},
      {"betas", DType::kFloat32, {10}},
      {"expression", DType::kFloat32, {10}},
      {"full_pose", DType::kFloat32, {55, 3, 3}},
      {"joints", DType::kFloat32, {127, 3}},
      {"vertices", DType::kFloat32, {10475, 3}},
      {"proj_joints", DType::kFloat32, {127, 2}},
      {"v_shaped", DType::kFloat64, {}},  // Object array: skipped when parsing.
      {"shift_x", DType::kFloat64, {}},
      {"shift_y", DType::kFloat64, {}},
      {"transl", DType::kFloat64, {3}},
      {"focal_length_in_mm", DType::kFloat64, {}},
      {"focal_length_in_px", DType::kFloat64, {}},
      {"center", DType::kFloat32, {2}},
      {"sensor_width", DType::kInt64, {}},
  };
  const std::vector<std::string> keys = formats::ListNpzKeys(bytes.data(), bytes.size(), "test");
  ASSERT_EQ(keys.size(), expected.size());
  for (size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(keys[i], expected[i].key);
  formats::NpzReadOptions skip;
  skip.skip_object_arrays = true;
  const formats::NpzArchive npz = formats::ParseNpz(bytes.data(), bytes.size(), "test", skip);
  EXPECT_EQ(npz.count("v_shaped"), 0u);
  for (const Expected& e : expected) {
    if (std::string(e.key) == "v_shaped") continue;
    ASSERT_EQ(npz.count(e.key), 1u) << e.key;
    EXPECT_EQ(npz.at(e.key).dtype, e.dtype) << e.key;
    EXPECT_EQ(npz.at(e.key).shape, e.shape) << e.key;
  }
  EXPECT_EQ(npz.at("fname").ToStrings()[0], "S001_frame_000001.jpg_003");
  EXPECT_EQ(npz.at("sensor_width").ToInt64()[0], 36);
  EXPECT_EQ(npz.at("focal_length_in_px").ToDouble()[0], 5000.0);
  // Without the object array every member parses.
  synth::ExposeWriterOptions no_object;
  no_object.write_v_shaped = false;
  const std::vector<uint8_t> plain = synth::SerializeExposeParams(obs, obs.detections[3], "x", no_object);
  EXPECT_EQ(formats::ParseNpz(plain.data(), plain.size(), "test").size(), expected.size() - 1);
}

TEST(ExposeWriterTest, MembersAreDeflatedWithZip64LocalHeaders) {
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kFist, 3);
  const std::vector<uint8_t> bytes = synth::SerializeExposeParams(obs, obs.detections[0], "f", {});
  const formats::ZipReader zip(bytes.data(), bytes.size(), "test");
  for (const formats::ZipEntry& e : zip.entries()) {
    EXPECT_EQ(e.method, formats::kZipDeflated) << e.name;
    // Local header: the sizes are the ZIP64 sentinel, the real ones in the extra field.
    const uint8_t* local = bytes.data() + e.local_header_offset;
    uint32_t csize;
    std::memcpy(&csize, local + 18, 4);
    EXPECT_EQ(csize, 0xffffffffu) << e.name;
  }
  // The zero vertices deflate to almost nothing.
  const formats::ZipEntry* vertices = zip.Find("vertices.npy");
  ASSERT_NE(vertices, nullptr);
  EXPECT_EQ(vertices->uncompressed_size, 128u + 10475 * 3 * 4);
  EXPECT_LT(vertices->compressed_size, 1000u);
}

TEST(ExposeWriterTest, PosesAndJointsAreTheDetectionsAndFingersComeFromFullPose) {
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kCount, 5);
  const synth::SynthDetection& d = obs.detections[2];
  const std::vector<uint8_t> bytes = synth::SerializeExposeParams(obs, d, "f", {});
  formats::NpzReadOptions skip;
  skip.skip_object_arrays = true;
  const formats::NpzArchive npz = formats::ParseNpz(bytes.data(), bytes.size(), "t", skip);
  const std::vector<float> full = npz.at("full_pose").ToFloat();
  EXPECT_EQ(full, d.rotations);
  const std::vector<float> left = npz.at("left_hand_pose").ToFloat();
  EXPECT_TRUE(std::equal(left.begin(), left.end(), d.rotations.begin() + 25 * 9));
  const std::vector<float> body = npz.at("body_pose").ToFloat();
  EXPECT_TRUE(std::equal(body.begin(), body.end(), d.rotations.begin() + 9));
  const std::vector<float> joints = npz.at("joints").ToFloat();
  EXPECT_TRUE(std::equal(d.joints.begin(), d.joints.end(), joints.begin()));
  // Fingertips (rows 66..75) lie beyond the last finger joints.
  const std::vector<float> expected =
      synth::ExposeJoints({d.joints.data(), d.global_rotations.data(), obs.people[0].rest_offsets.data(),
                    obs.people[0].height_m});
  EXPECT_EQ(joints, expected);
  const int tip = 67, last = 27;  // Left index tip, left index3.
  double dist = 0;
  for (int k = 0; k < 3; ++k) dist += std::pow(joints[3 * tip + k] - joints[3 * last + k], 2);
  EXPECT_GT(std::sqrt(dist), 0.01);
  EXPECT_LT(std::sqrt(dist), 0.04);
}

TEST(ExposeWriterTest, ExposesCameraRecoversTheMetricRoot) {
  synth::SynthCorruptionOptions complete;
  complete.gap_probability = 0;
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kWalkForward, 30, complete);
  ASSERT_GE(obs.detections.size(), 30u);
  const synth::SynthCamera& cam = obs.camera;
  for (int i : {0, 15, 29}) {
    const synth::SynthDetection& d = obs.detections[i];
    const std::vector<uint8_t> bytes = synth::SerializeExposeParams(obs, d, "f", {});
    formats::NpzReadOptions skip;
    skip.skip_object_arrays = true;
    const formats::NpzArchive npz = formats::ParseNpz(bytes.data(), bytes.size(), "t", skip);
    const std::vector<double> t = npz.at("transl").ToDouble();
    const std::vector<float> c = npz.at("center").ToFloat();
    const double f = npz.at("focal_length_in_px").ToDouble()[0];
    const double F = cam.focal_px;
    // The recovery the header documents.
    EXPECT_NEAR(t[2] * F / f, d.transl[2], 1e-9);
    EXPECT_NEAR(t[0] + (c[0] - 0.5 * cam.image_width) * t[2] / f, d.transl[0], 1e-4);
    EXPECT_NEAR(t[1] + (c[1] - 0.5 * cam.image_height) * t[2] / f, d.transl[1], 1e-4);
    // The box centre is the centre of the projected joints, and shift_x/y encode it.
    EXPECT_NEAR(npz.at("shift_x").ToDouble()[0], -(c[0] / cam.image_width - 0.5), 1e-6);
    EXPECT_NEAR(npz.at("shift_y").ToDouble()[0], (c[1] - 0.5 * cam.image_height) / cam.image_width,
                1e-6);
    // proj_joints are crop coordinates: inside [-1, 1], the box being 1.2x the joints.
    for (float v : npz.at("proj_joints").ToFloat()) EXPECT_LE(std::abs(v), 1.0f);
  }
}

TEST(ExposeWriterTest, WritesOneFolderPerDetectionNamedAfterImageAndRunIndex) {
  synth::SynthCorruptionOptions o;
  o.spurious_probability = 1.0;
  const synth::SynthObservation obs = Observe(synth::SynthMotion::kHandshake, 12, o);
  const std::string dir = ::testing::TempDir() + "/expose_writer_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  const synth::ExposeWriteStats stats = synth::WriteExposeVideo(dir, "S001C002P003R001A058", obs, {});
  EXPECT_EQ(stats.files, static_cast<int64_t>(obs.detections.size()));
  int64_t total = 0;
  for (size_t i = 0; i < obs.detections.size(); ++i) {
    char name[96];
    std::snprintf(name, sizeof(name), "S001C002P003R001A058_frame_%06d.jpg_%03zu",
                  obs.detections[i].frame, i);
    const std::string path = dir + "/" + name + "/" + name + "_params.npz";
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    total += static_cast<int64_t>(std::filesystem::file_size(path));
    EXPECT_EQ(formats::ReadNpzMember(path, "fname").ToStrings()[0], name);
  }
  EXPECT_EQ(total, stats.bytes);
  std::filesystem::remove_all(dir);
}

TEST(ExposeWriterTest, RejectsInvalidOptions) {
  synth::ExposeWriterOptions o;
  o.deflate_level = 0;
  EXPECT_NE(o.Check(), "");
  o = synth::ExposeWriterOptions();
  o.image_extension = "jpg";
  EXPECT_NE(o.Check(), "");
  EXPECT_EQ(synth::ExposeWriterOptions().Check(), "");
  EXPECT_EQ(synth::ExposeImageName("V", 12, ".png"), "V_frame_000012.png");
}

}  // namespace
}  // namespace dsag::prep
