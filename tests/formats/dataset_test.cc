#include "formats/dataset.h"

#include <gtest/gtest.h>

#include <hdf5.h>
#include <tbb/parallel_for.h>
#include <unistd.h>
#include <chrono>
#include <thread>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>

#include "core/error.h"
#include "core/skeleton.h"
#include "formats/hdf5_handle.h"

namespace dsag::formats {
namespace {

namespace fs = std::filesystem;

struct Shape {
  int frames;
  int actors;
};

// A dataset of random (finite) values; rotations left out when asked, as in a
// generated set.
core::Dataset RandomDataset(const std::vector<Shape>& shapes, uint32_t seed,
                            bool with_rotations = true,
                            core::Topology topology = core::Topology::kSmpl24) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> value(-2.0f, 2.0f);
  core::Dataset d;
  d.skeleton = core::MakeSkeleton(topology);
  const int J = d.skeleton.num_joints();
  d.class_names = {"drink water", "eat meal", "hand waving"};
  d.class_source_ids = {1, 2, 23};
  d.provenance.source = "synth";
  d.provenance.dsag_version = "0.1.0";
  d.provenance.git_sha = "0123456789ab";
  d.provenance.command_line = "dsag synth --seed 7";
  d.provenance.config_yaml = "seed: 7\nclasses: [1, 2, 23]\n";
  d.provenance.created_utc = "2026-12-12T05:00:00Z";
  for (size_t i = 0; i < shapes.size(); ++i) {
    core::Sequence s;
    char name[64];
    std::snprintf(name, sizeof(name), "S%03zuC001P%03zuR001A%03d", i + 1, i + 2,
                  static_cast<int>(i % 3) + 1);
    s.name = name;
    s.label = static_cast<int>(i % 3);
    s.num_frames = shapes[i].frames;
    s.fps = i % 2 ? 25.0 : 30.0;
    s.setup = static_cast<int>(i) + 1;
    s.camera = i == 1 ? -1 : 2;
    s.performer = static_cast<int>(i) + 2;
    s.replication = 1;
    for (int p = 0; p < shapes[i].actors; ++p) {
      core::ActorMotion a;
      const size_t T = shapes[i].frames;
      for (size_t k = 0; k < T * J * 3; ++k) a.joints.push_back(value(rng));
      for (size_t k = 0; k < T * 3; ++k) a.root.push_back(value(rng));
      if (with_rotations)
        for (size_t k = 0; k < T * J * 6; ++k) a.rotations_6d.push_back(value(rng));
      for (size_t t = 0; t < T; ++t) a.valid.push_back(rng() % 4 ? 1 : 0);
      for (int k = 0; k < J * 3; ++k) a.rest_offsets.push_back(value(rng));
      s.actors.push_back(std::move(a));
    }
    d.sequences.push_back(std::move(s));
  }
  return d;
}

// Index of the first element whose bits differ, or -1 when bit-identical.
template <typename T>
int64_t FirstDifference(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return -2;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(T)) != 0) return static_cast<int64_t>(i);
  return -1;
}

void ExpectSameSequence(const core::Sequence& a, const core::Sequence& b) {
  SCOPED_TRACE(a.name);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.label, b.label);
  EXPECT_EQ(a.num_frames, b.num_frames);
  EXPECT_EQ(a.fps, b.fps);
  EXPECT_EQ(a.setup, b.setup);
  EXPECT_EQ(a.camera, b.camera);
  EXPECT_EQ(a.performer, b.performer);
  EXPECT_EQ(a.replication, b.replication);
  EXPECT_EQ(a.splits, b.splits);
  EXPECT_EQ(a.columns, b.columns);
  ASSERT_EQ(a.actors.size(), b.actors.size());
  for (size_t p = 0; p < a.actors.size(); ++p) {
    SCOPED_TRACE("actor " + std::to_string(p));
    EXPECT_EQ(FirstDifference(a.actors[p].joints, b.actors[p].joints), -1);
    EXPECT_EQ(FirstDifference(a.actors[p].root, b.actors[p].root), -1);
    EXPECT_EQ(FirstDifference(a.actors[p].rotations_6d, b.actors[p].rotations_6d), -1);
    EXPECT_EQ(FirstDifference(a.actors[p].valid, b.actors[p].valid), -1);
    EXPECT_EQ(FirstDifference(a.actors[p].rest_offsets, b.actors[p].rest_offsets), -1);
  }
}

void ExpectSameDataset(const core::Dataset& a, const core::Dataset& b) {
  EXPECT_EQ(a.skeleton.Id(), b.skeleton.Id());
  EXPECT_EQ(a.skeleton.names, b.skeleton.names);
  EXPECT_EQ(a.skeleton.parents, b.skeleton.parents);
  EXPECT_EQ(a.class_names, b.class_names);
  EXPECT_EQ(a.class_source_ids, b.class_source_ids);
  EXPECT_EQ(a.provenance.source, b.provenance.source);
  EXPECT_EQ(a.provenance.dsag_version, b.provenance.dsag_version);
  EXPECT_EQ(a.provenance.git_sha, b.provenance.git_sha);
  EXPECT_EQ(a.provenance.command_line, b.provenance.command_line);
  EXPECT_EQ(a.provenance.config_yaml, b.provenance.config_yaml);
  EXPECT_EQ(a.provenance.created_utc, b.provenance.created_utc);
  ASSERT_EQ(a.rejects.size(), b.rejects.size());
  for (size_t r = 0; r < a.rejects.size(); ++r) {
    EXPECT_EQ(a.rejects[r].name, b.rejects[r].name);
    EXPECT_EQ(a.rejects[r].reason, b.rejects[r].reason);
    EXPECT_EQ(a.rejects[r].detail, b.rejects[r].detail);
  }
  ASSERT_EQ(a.sequences.size(), b.sequences.size());
  for (size_t i = 0; i < a.sequences.size(); ++i)
    ExpectSameSequence(a.sequences[i], b.sequences[i]);
}

std::vector<uint8_t> Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
}

void PutBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

bool AnyContains(const std::vector<std::string>& problems, const std::string& a,
                 const std::string& b = "") {
  for (const auto& p : problems)
    if (p.find(a) != std::string::npos && p.find(b) != std::string::npos) return true;
  return false;
}

// Edits a file with plain HDF5 calls, as another tool would; HDF5 keeps the
// chunk checksums consistent, so only the edited content differs.
void EditWithHdf5(const std::string& path, const std::function<void(hid_t)>& edit) {
  auto lock = h5::Lock();
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  edit(file);
  ASSERT_GE(H5Fclose(file), 0);
}

class DatasetFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    // A parameterised test's name holds a '/' ("Name/0"): one folder, not two.
    std::string name = info->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = fs::temp_directory_path() /
           ("dsag_dataset_test_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::vector<std::string> Listing() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

  fs::path dir_;
};

TEST_F(DatasetFileTest, RoundTripsOneAndTwoActorSequencesBitExactly) {
  core::Dataset d = RandomDataset({{5, 1}, {17, 2}, {300, 1}, {1, 2}, {64, 2}}, 1);
  d.rejects = {{"S009C001P001R001A001", "not_front_facing", "yaw 81.0 deg > 60 deg"}};
  const std::string path = Path("d.h5");
  WriteDataset(path, d);
  const core::Dataset back = ReadDataset(path);
  ExpectSameDataset(d, back);
  EXPECT_EQ(back.MaxActors(), 2);
  EXPECT_EQ(back.TotalFrames(), 5 + 17 + 300 + 1 + 64);
}

TEST_F(DatasetFileTest, ReadSequenceReturnsThatSequenceOnly) {
  const core::Dataset d = RandomDataset({{40, 2}, {9, 1}, {700, 2}, {3, 1}}, 2);
  const std::string path = Path("d.h5");
  DatasetWriteOptions options;
  options.chunk_frames = 16;  // Sequences straddle chunks.
  WriteDataset(path, d, options);
  const DatasetReader reader(path);
  EXPECT_EQ(reader.num_sequences(), 4);
  EXPECT_EQ(reader.total_frames(), 752);
  EXPECT_EQ(reader.max_actors(), 2);
  EXPECT_TRUE(reader.has_rotations());
  EXPECT_EQ(reader.skeleton().Id(), "smpl24");
  ExpectSameSequence(d.sequences[2], reader.ReadSequence(2));
  ExpectSameSequence(d.sequences[1], reader.ReadSequence(1));
  EXPECT_EQ(reader.IndexOf(d.sequences[3].name), 3);
  EXPECT_EQ(reader.IndexOf("S999C001P001R001A001"), -1);
  const auto found = reader.FindSequence(d.sequences[0].name);
  ASSERT_TRUE(found.has_value());
  ExpectSameSequence(d.sequences[0], *found);
  EXPECT_FALSE(reader.FindSequence("nope").has_value());
  EXPECT_THROW(reader.ReadSequence(4), core::UsageError);
  EXPECT_THROW(reader.ReadSequence(-1), core::UsageError);
  // Metadata alone carries everything but frames.
  EXPECT_EQ(reader.metadata()[2].num_frames, 700);
  EXPECT_TRUE(reader.metadata()[2].actors[1].joints.empty());
  EXPECT_EQ(FirstDifference(reader.metadata()[2].actors[1].rest_offsets,
                            d.sequences[2].actors[1].rest_offsets),
            -1);
}

TEST_F(DatasetFileTest, ReadsSequencesConcurrentlyFromTbbTasks) {
  std::vector<Shape> shapes;
  for (int i = 0; i < 40; ++i) shapes.push_back({7 + 13 * (i % 5), 1 + i % 2});
  const core::Dataset d = RandomDataset(shapes, 3);
  const std::string path = Path("d.h5");
  DatasetWriteOptions options;
  options.chunk_frames = 8;
  WriteDataset(path, d, options);
  const DatasetReader reader(path);
  std::vector<core::Sequence> read(d.sequences.size());
  tbb::parallel_for(size_t{0}, read.size(), [&](size_t i) { read[i] = reader.ReadSequence(i); });
  for (size_t i = 0; i < read.size(); ++i) ExpectSameSequence(d.sequences[i], read[i]);
}

TEST_F(DatasetFileTest, ReadAllJointsMatchesHdf5sOwnDecoding) {
  const core::Dataset d = RandomDataset({{100, 2}, {33, 1}, {250, 2}}, 4);
  const std::string path = Path("d.h5");
  DatasetWriteOptions options;
  options.chunk_frames = 32;
  WriteDataset(path, d, options);
  const std::vector<float> ours = DatasetReader(path).ReadAllJoints();
  std::vector<float> reference(ours.size(), -1.0f);
  {
    auto lock = h5::Lock();
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t set = H5Dopen2(file, "/frames/joints", H5P_DEFAULT);
    ASSERT_GE(H5Dread(set, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, reference.data()), 0);
    H5Dclose(set);
    H5Fclose(file);
  }
  EXPECT_EQ(ours.size(), size_t{383} * 2 * 24 * 3);
  EXPECT_EQ(FirstDifference(ours, reference), -1);
  // Slot 1 of a one-actor sequence is zero.
  const size_t row = 100 + 5;  // Frame 5 of the second sequence.
  EXPECT_EQ(ours[(row * 2 + 1) * 24 * 3 + 7], 0.0f);
}

struct FilterCase {
  bool shuffle;
  int deflate;
  bool fletcher32;
  int64_t chunk_frames;
};

class DatasetFilterTest : public DatasetFileTest,
                          public ::testing::WithParamInterface<FilterCase> {};

TEST_P(DatasetFilterTest, RoundTripsWithEveryFilterCombination) {
  const FilterCase c = GetParam();
  const core::Dataset d = RandomDataset({{11, 1}, {30, 2}, {2, 1}}, 5);
  DatasetWriteOptions options;
  options.shuffle = c.shuffle;
  options.deflate_level = c.deflate;
  options.fletcher32 = c.fletcher32;
  options.chunk_frames = c.chunk_frames;
  const std::string path = Path("d.h5");
  WriteDataset(path, d, options);
  ExpectSameDataset(d, ReadDataset(path));
  EXPECT_TRUE(ValidateDataset(path).ok);
}

INSTANTIATE_TEST_SUITE_P(Filters, DatasetFilterTest,
                         ::testing::Values(FilterCase{true, 4, true, 256},
                                           FilterCase{false, 4, true, 7},
                                           FilterCase{true, 0, true, 5},
                                           FilterCase{true, 9, false, 1},
                                           FilterCase{false, 0, false, 3}));

TEST_F(DatasetFileTest, WritesAndReadsAnEmptyDataset) {
  core::Dataset d;
  d.skeleton = core::MakeSkeleton(core::Topology::kSmplh52);
  d.provenance.source = "generated";
  const std::string path = Path("empty.h5");
  WriteDataset(path, d);
  const ValidationReport report = ValidateDataset(path);
  EXPECT_TRUE(report.ok) << report.Summary();
  const DatasetReader reader(path);
  EXPECT_EQ(reader.num_sequences(), 0);
  EXPECT_EQ(reader.total_frames(), 0);
  EXPECT_EQ(reader.max_actors(), 1);
  EXPECT_FALSE(reader.has_rotations());
  EXPECT_TRUE(reader.ReadAllJoints().empty());
  const core::Dataset back = ReadDataset(path);
  EXPECT_TRUE(back.sequences.empty());
  EXPECT_EQ(back.skeleton.num_joints(), 52);
  EXPECT_EQ(back.provenance.source, "generated");
}

TEST_F(DatasetFileTest, KeepsColumnsAndSplitsPerSequence) {
  core::Dataset d = RandomDataset({{4, 1}, {6, 2}, {5, 1}}, 6);
  d.sequences[0].splits = {{"cs", 0}, {"cv", 1}};
  d.sequences[1].splits = {{"cs", 1}};
  d.sequences[2].splits = {{"cs", 0}, {"cv", 0}};
  d.sequences[0].columns = {{"refine_jitter", 0.25}, {"filter_yaw_deg", -12.5}};
  d.sequences[2].columns = {{"refine_jitter", 1e-9}};
  const std::string path = Path("d.h5");
  WriteDataset(path, d);
  const core::Dataset back = ReadDataset(path);
  ASSERT_EQ(back.sequences.size(), 3u);
  EXPECT_EQ(back.sequences[0].splits, d.sequences[0].splits);
  EXPECT_EQ(back.sequences[1].splits, (std::map<std::string, uint8_t>{{"cs", 1}}));
  EXPECT_EQ(back.sequences[2].splits, d.sequences[2].splits);
  EXPECT_EQ(back.sequences[0].columns, d.sequences[0].columns);
  EXPECT_TRUE(back.sequences[1].columns.empty());
  EXPECT_EQ(back.sequences[2].columns, d.sequences[2].columns);
  // On disk: a missing split is 255 and a missing column NaN.
  auto lock = h5::Lock();
  const h5::File file = h5::File::Open(path);
  const auto cv = h5::Array::Open(file, "/sequences/split_cv").ReadAll<uint8_t>();
  EXPECT_EQ(cv, (std::vector<uint8_t>{1, kSplitUnassigned, 0}));
  const auto yaw = h5::Array::Open(file, "/sequences/filter_yaw_deg").ReadAll<double>();
  ASSERT_EQ(yaw.size(), 3u);
  EXPECT_EQ(yaw[0], -12.5);
  EXPECT_TRUE(std::isnan(yaw[1]) && std::isnan(yaw[2]));
}

TEST_F(DatasetFileTest, RefusesColumnsOutsideTheNamingScheme) {
  core::Dataset d = RandomDataset({{4, 1}}, 7);
  d.sequences[0].columns = {{"jitter", 1.0}};
  EXPECT_THROW(WriteDataset(Path("d.h5"), d), core::InputError);
  d.sequences[0].columns = {{"refine_a/b", 1.0}};
  EXPECT_THROW(WriteDataset(Path("d.h5"), d), core::InputError);
  d.sequences[0].columns.clear();
  d.sequences[0].splits = {{"cs", 2}};
  EXPECT_THROW(WriteDataset(Path("d.h5"), d), core::InputError);
  EXPECT_TRUE(Listing().empty());
}

TEST_F(DatasetFileTest, KeepsRejects) {
  core::Dataset d = RandomDataset({{3, 1}}, 8);
  d.rejects = {{"S001C001P001R001A050", "contact", "min hand distance 0.02 m < 0.05 m"},
               {"S002C003P008R002A010", "too_short", "12 frames < 30"}};
  const std::string path = Path("d.h5");
  WriteDataset(path, d);
  const DatasetReader reader(path);
  ASSERT_EQ(reader.rejects().size(), 2u);
  EXPECT_EQ(reader.rejects()[1].name, "S002C003P008R002A010");
  EXPECT_EQ(reader.rejects()[1].reason, "too_short");
  EXPECT_EQ(reader.rejects()[0].detail, "min hand distance 0.02 m < 0.05 m");
}

TEST_F(DatasetFileTest, OmitsRotationsWhenNoActorHasThem) {
  const core::Dataset d = RandomDataset({{10, 2}, {4, 1}}, 9, /*with_rotations=*/false);
  const std::string path = Path("generated.h5");
  WriteDataset(path, d);
  const DatasetReader reader(path);
  EXPECT_FALSE(reader.has_rotations());
  ExpectSameSequence(d.sequences[0], reader.ReadSequence(0));
  EXPECT_TRUE(ValidateDataset(path).ok);

  core::Dataset mixed = RandomDataset({{10, 2}}, 9);
  mixed.sequences[0].actors[1].rotations_6d.clear();
  EXPECT_THROW(WriteDataset(Path("mixed.h5"), mixed), core::InputError);
}

TEST_F(DatasetFileTest, WritesIdenticalBytesForIdenticalInput) {
  const core::Dataset d = RandomDataset({{20, 2}, {7, 1}}, 10);
  WriteDataset(Path("a.h5"), d);
  // Object headers must carry no timestamps: a write a second later is the same.
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  WriteDataset(Path("b.h5"), d);
  EXPECT_EQ(Bytes(Path("a.h5")), Bytes(Path("b.h5")));
}

// The dataset without frames, as WriteDatasetStreaming takes it.
core::Dataset MetadataOf(const core::Dataset& d) {
  core::Dataset meta = d;
  for (auto& s : meta.sequences)
    for (auto& a : s.actors) {
      a.rotations_6d.clear();
      a.root.clear();
      a.joints.clear();
      a.valid.clear();
    }
  return meta;
}

TEST_F(DatasetFileTest, StreamingWriteGivesTheSameBytesAsWholeWrite) {
  core::Dataset d = RandomDataset({{300, 2}, {7, 1}, {600, 1}, {1, 2}}, 21);
  d.rejects = {{"S001C001P001R001A050", "contact", "actor distance 0.010 m"}};
  WriteDataset(Path("whole.h5"), d);
  std::vector<int64_t> asked;
  WriteDatasetStreaming(Path("streamed.h5"), MetadataOf(d), true,
                        [&](int64_t i) -> const core::Sequence& {
                          asked.push_back(i);
                          return d.sequences[i];
                        });
  EXPECT_EQ(asked, (std::vector<int64_t>{0, 1, 2, 3}));
  EXPECT_EQ(Bytes(Path("whole.h5")), Bytes(Path("streamed.h5")));
}

TEST_F(DatasetFileTest, StreamingWriteRefusesASequenceOtherThanAnnounced) {
  const core::Dataset d = RandomDataset({{20, 1}, {30, 1}}, 22);
  const std::string path = Path("s.h5");
  try {
    WriteDatasetStreaming(path, MetadataOf(d), true, [&](int64_t i) -> const core::Sequence& {
      return d.sequences[1 - i];  // Out of order.
    });
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not the one announced"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  // A sequence without the rotations the file was announced with.
  core::Dataset no_rot = d;
  for (auto& s : no_rot.sequences)
    for (auto& a : s.actors) a.rotations_6d.clear();
  EXPECT_THROW(WriteDatasetStreaming(
                   path, MetadataOf(d), true,
                   [&](int64_t i) -> const core::Sequence& { return no_rot.sequences[i]; }),
               core::InputError);
  EXPECT_EQ(Listing(), std::vector<std::string>{});
}

TEST_F(DatasetFileTest, AtomicWriteLeavesOnlyTheTarget) {
  const core::Dataset d = RandomDataset({{5, 1}}, 11);
  WriteDataset(Path("d.h5"), d);
  EXPECT_EQ(Listing(), std::vector<std::string>{"d.h5"});
  // Overwriting replaces the file in one step.
  const core::Dataset e = RandomDataset({{9, 2}}, 12);
  WriteDataset(Path("d.h5"), e);
  EXPECT_EQ(Listing(), std::vector<std::string>{"d.h5"});
  EXPECT_EQ(ReadDataset(Path("d.h5")).sequences[0].num_frames, 9);
}

TEST_F(DatasetFileTest, FailedWriteKeepsTheTargetAndRemovesTheTempFile) {
  const core::Dataset good = RandomDataset({{5, 1}}, 13);
  const std::string path = Path("d.h5");
  WriteDataset(path, good);
  const std::vector<uint8_t> before = Bytes(path);

  core::Dataset bad = RandomDataset({{5, 1}}, 14);
  bad.sequences[0].actors[0].joints[7] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(WriteDataset(path, bad), core::InputError);
  EXPECT_EQ(Bytes(path), before);
  EXPECT_EQ(Listing(), std::vector<std::string>{"d.h5"});

  // The rename itself fails (the target is a non-empty folder) after the temp
  // file was written and validated: it must still go.
  fs::create_directories(dir_ / "taken" / "inside");
  EXPECT_THROW(WriteDataset(Path("taken"), good), core::InputError);
  EXPECT_TRUE(fs::is_directory(dir_ / "taken" / "inside"));
  EXPECT_EQ(Listing(), (std::vector<std::string>{"d.h5", "taken"}));
}

TEST(DatasetWriteOptionsTest, CheckNamesTheBadValue) {
  DatasetWriteOptions options;
  EXPECT_EQ(options.Check(), "");
  options.chunk_frames = 0;
  EXPECT_NE(options.Check().find("chunk_frames"), std::string::npos);
  options.chunk_frames = 64;
  options.deflate_level = 10;
  EXPECT_NE(options.Check().find("deflate_level"), std::string::npos);
  EXPECT_THROW(WriteDataset("/tmp/never-written.h5", core::Dataset(), options), core::UsageError);
}

// ---------------------------------------------------------------- validation

class DatasetValidateTest : public DatasetFileTest {
 protected:
  void SetUp() override {
    DatasetFileTest::SetUp();
    path_ = Path("d.h5");
    DatasetWriteOptions options;
    options.chunk_frames = 16;
    WriteDataset(path_, RandomDataset({{20, 1}, {35, 2}, {9, 1}}, 21), options);
  }
  std::string path_;
};

TEST_F(DatasetValidateTest, AcceptsAFileWeWrote) {
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(report.ok) << report.Summary();
  EXPECT_TRUE(report.problems.empty());
  const std::vector<uint8_t> bytes = Bytes(path_);
  const ValidationReport image = ValidateDatasetImage(bytes.data(), bytes.size(), "memory");
  EXPECT_TRUE(image.ok) << image.Summary();
  EXPECT_EQ(image.source, "memory");
}

TEST_F(DatasetValidateTest, DetectsAFlippedByteInAJointsChunk) {
  haddr_t address = HADDR_UNDEF;
  hsize_t size = 0;
  {
    auto lock = h5::Lock();
    const hid_t file = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t set = H5Dopen2(file, "/frames/joints", H5P_DEFAULT);
    const hid_t space = H5Dget_space(set);
    hsize_t offset[4];
    unsigned mask = 0;
    // Chunk 1 holds frames 16..31: the end of sequence 0 and the start of 1.
    ASSERT_GE(H5Dget_chunk_info(set, space, 1, offset, &mask, &address, &size), 0);
    EXPECT_EQ(offset[0], 16u);
    H5Sclose(space);
    H5Dclose(set);
    H5Fclose(file);
  }
  std::vector<uint8_t> bytes = Bytes(path_);
  ASSERT_GT(size, 8u);
  ASSERT_LE(address + size, bytes.size());
  bytes[address + size / 2] ^= 0x5a;
  PutBytes(path_, bytes);

  const ValidationReport report = ValidateDataset(path_);
  EXPECT_FALSE(report.ok);
  EXPECT_TRUE(AnyContains(report.problems, "/frames/joints", "checksum")) << report.Summary();
  EXPECT_TRUE(AnyContains(report.problems, "rows 16..31")) << report.Summary();
  const ValidationReport image = ValidateDatasetImage(bytes.data(), bytes.size(), "memory");
  EXPECT_TRUE(AnyContains(image.problems, "/frames/joints", "checksum")) << image.Summary();

  // The reader opens (metadata is intact) and refuses the damaged sequences only.
  const DatasetReader reader(path_);
  EXPECT_NO_THROW(reader.ReadSequence(2));
  try {
    reader.ReadSequence(0);
    ADD_FAILURE() << "expected a checksum error";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.source(), path_);
    EXPECT_EQ(e.field(), "/frames/joints");
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
}

TEST_F(DatasetValidateTest, ReportsATruncatedFile) {
  const std::vector<uint8_t> bytes = Bytes(path_);
  const size_t cut = bytes.size() * 2 / 3;
  fs::resize_file(path_, cut);
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_FALSE(report.ok);
  EXPECT_TRUE(AnyContains(report.problems, "truncated")) << report.Summary();
  const ValidationReport image = ValidateDatasetImage(bytes.data(), cut, "memory");
  EXPECT_TRUE(AnyContains(image.problems, "truncated")) << image.Summary();
  EXPECT_THROW(DatasetReader reader(path_), core::InputError);
  // Cut inside the superblock: HDF5 cannot even find one.
  const ValidationReport stub = ValidateDatasetImage(bytes.data(), 40, "stub");
  EXPECT_FALSE(stub.ok);
  const ValidationReport none = ValidateDatasetImage(bytes.data(), 0, "empty");
  EXPECT_FALSE(none.ok);
}

TEST_F(DatasetValidateTest, ReportsAFrameOffsetPastFrames) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t set = H5Dopen2(file, "/sequences/frame_offset", H5P_DEFAULT);
    const int64_t offsets[3] = {0, 20, 70};  // F = 64.
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, offsets), 0);
    H5Dclose(set);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_FALSE(report.ok);
  EXPECT_TRUE(AnyContains(report.problems, "/sequences/frame_offset", "points past /frames"))
      << report.Summary();
  try {
    DatasetReader reader(path_);
    ADD_FAILURE() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.source(), path_);
    EXPECT_EQ(e.field(), "/sequences/frame_offset");
    EXPECT_NE(std::string(e.what()).find("70 + num_frames 9"), std::string::npos) << e.what();
  }
}

TEST_F(DatasetValidateTest, ReportsOverlappingSequences) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t set = H5Dopen2(file, "/sequences/frame_offset", H5P_DEFAULT);
    const int64_t offsets[3] = {0, 10, 55};
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, offsets), 0);
    H5Dclose(set);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(AnyContains(report.problems, "starts at frame 10, expected 20")) << report.Summary();
}

TEST_F(DatasetValidateTest, ReportsNaNInJointsWithItsFrameAndActor) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t set = H5Dopen2(file, "/frames/joints", H5P_DEFAULT);
    const hid_t space = H5Dget_space(set);
    const hsize_t start[4] = {23, 1, 5, 2}, count[4] = {1, 1, 1, 1};
    H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
    const hid_t mem = H5Screate_simple(4, count, nullptr);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_FLOAT, mem, space, H5P_DEFAULT, &nan), 0);
    H5Sclose(mem);
    H5Sclose(space);
    H5Dclose(set);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_FALSE(report.ok);
  ASSERT_EQ(report.problems.size(), 1u) << report.Summary();  // No checksum complaint.
  EXPECT_NE(report.problems[0].find("NaN in /frames/joints at frame 23 actor 1"), std::string::npos)
      << report.Summary();
  const DatasetReader reader(path_);
  EXPECT_NO_THROW(reader.ReadSequence(0));
  EXPECT_THROW(reader.ReadSequence(1), core::InputError);
}

TEST_F(DatasetValidateTest, RejectsFormatVersion3Clearly) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t attr = H5Aopen(file, "format_version", H5P_DEFAULT);
    const int64_t three = 3;
    ASSERT_GE(H5Awrite(attr, H5T_NATIVE_INT64, &three), 0);
    H5Aclose(attr);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_FALSE(report.ok);
  EXPECT_TRUE(
      AnyContains(report.problems, "format_version 3 is not supported (this build reads 1 to 2)"))
      << report.Summary();
  try {
    DatasetReader reader(path_);
    ADD_FAILURE() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("format_version 3 is not supported (this build reads 1 to 2)"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(DatasetValidateTest, NamesTheFileAndObjectOfAMissingDataset) {
  EditWithHdf5(path_,
               [](hid_t file) { ASSERT_GE(H5Ldelete(file, "/frames/root", H5P_DEFAULT), 0); });
  try {
    DatasetReader reader(path_);
    ADD_FAILURE() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.source(), path_);
    EXPECT_EQ(e.field(), "/frames/root");
    EXPECT_NE(std::string(e.what()).find("is missing"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(AnyContains(ValidateDataset(path_).problems, "/frames/root: is missing"));
}

TEST_F(DatasetValidateTest, NamesExpectedAndFoundTypeOfAWrongColumn) {
  EditWithHdf5(path_, [](hid_t file) {
    ASSERT_GE(H5Ldelete(file, "/sequences/label", H5P_DEFAULT), 0);
    const hsize_t n = 3;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t set = H5Dcreate2(file, "/sequences/label", H5T_IEEE_F64LE, space, H5P_DEFAULT,
                                 H5P_DEFAULT, H5P_DEFAULT);
    const double labels[3] = {0, 1, 2};
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, labels), 0);
    H5Dclose(set);
    H5Sclose(space);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(AnyContains(report.problems,
                          "/sequences/label: expected integers (N=3,), found float64 (3,)"))
      << report.Summary();
}

TEST_F(DatasetValidateTest, ReportsLabelsOutsideTheClasses) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t set = H5Dopen2(file, "/sequences/label", H5P_DEFAULT);
    const int32_t labels[3] = {0, 3, -1};
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, labels), 0);
    H5Dclose(set);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(AnyContains(report.problems, "has label 3 outside [0, 3)")) << report.Summary();
  EXPECT_TRUE(AnyContains(report.problems, "has label -1 outside [0, 3)")) << report.Summary();
}

TEST_F(DatasetValidateTest, ReportsValidFlagsOutsideZeroOne) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t set = H5Dopen2(file, "/frames/valid", H5P_DEFAULT);
    std::vector<uint8_t> valid(64 * 2, 0);
    valid[2 * 3] = 7;      // Frame 3, actor 0.
    valid[2 * 5 + 1] = 1;  // Frame 5, slot 1 of a one-actor sequence.
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, valid.data()), 0);
    H5Dclose(set);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(AnyContains(report.problems, "values must be 0 or 1, found 7 at frame 3 actor 0"))
      << report.Summary();
  EXPECT_TRUE(AnyContains(report.problems, "frame 5 actor 1 is marked valid")) << report.Summary();
}

TEST_F(DatasetValidateTest, ReportsASkeletonThatIsNotATree) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t set = H5Dopen2(file, "/skeleton/parents", H5P_DEFAULT);
    std::vector<int32_t> parents(24);
    ASSERT_GE(H5Dread(set, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, parents.data()), 0);
    parents[4] = 7;  // 4 -> 7 -> 4: a cycle.
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, parents.data()), 0);
    H5Dclose(set);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(AnyContains(report.problems, "/skeleton/parents", "not a tree")) << report.Summary();
}

TEST_F(DatasetValidateTest, ReportsADamagedStringHeapBeforeHdf5ReadsIt) {
  std::vector<uint8_t> bytes = Bytes(path_);
  const uint8_t collection[8] = {'G', 'C', 'O', 'L', 1, 0, 0, 0};
  const auto at = std::search(bytes.begin(), bytes.end(), collection, collection + 8);
  ASSERT_NE(at, bytes.end());
  // The size of the first object (16 bytes in): far past the collection.
  const size_t first_size = static_cast<size_t>(at - bytes.begin()) + 16 + 8;
  bytes[first_size + 5] = 0x40;
  PutBytes(path_, bytes);
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_FALSE(report.ok);
  EXPECT_TRUE(AnyContains(report.problems, "global heap collection", "is damaged"))
      << report.Summary();
  EXPECT_TRUE(
      AnyContains(ValidateDatasetImage(bytes.data(), bytes.size(), "m").problems, "is damaged"));
}

TEST_F(DatasetValidateTest, RefusesAStringThatPointsAtAMissingHeapObject) {
  haddr_t address = HADDR_UNDEF;
  hsize_t size = 0;
  {
    auto lock = h5::Lock();
    const hid_t file = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t set = H5Dopen2(file, "/sequences/name", H5P_DEFAULT);
    const hid_t space = H5Dget_space(set);
    hsize_t offset[1];
    unsigned mask = 0;
    ASSERT_GE(H5Dget_chunk_info(set, space, 0, offset, &mask, &address, &size), 0);
    H5Sclose(space);
    H5Dclose(set);
    H5Fclose(file);
  }
  // Three references of (length u32, collection address u64, index u32).
  ASSERT_EQ(size, 3u * 16);
  std::vector<uint8_t> bytes = Bytes(path_);
  bytes[address + 16 + 12] = 0xe7;  // Sequence 1's object index -> 999.
  bytes[address + 16 + 13] = 0x03;
  PutBytes(path_, bytes);
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(AnyContains(report.problems, "/sequences/name", "string 1 refers to heap object 999"))
      << report.Summary();
  EXPECT_THROW(ReadDataset(path_), core::InputError);
}

TEST_F(DatasetValidateTest, ReportsParentsOutOfRangeBeforeWalkingThem) {
  EditWithHdf5(path_, [](hid_t file) {
    const hid_t set = H5Dopen2(file, "/skeleton/parents", H5P_DEFAULT);
    std::vector<int32_t> parents(24);
    ASSERT_GE(H5Dread(set, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, parents.data()), 0);
    parents[1] = 2;  // 1 -> 2 -> -1: a second root, reached while walking up from 1.
    parents[2] = -1;
    ASSERT_GE(H5Dwrite(set, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, parents.data()), 0);
    H5Dclose(set);
  });
  const ValidationReport report = ValidateDataset(path_);
  EXPECT_TRUE(AnyContains(report.problems, "joint 2 has parent -1, outside [0, J)"))
      << report.Summary();
}

TEST_F(DatasetValidateTest, ReportsAFileThatIsNotHdf5) {
  const std::string text = "name,label\nS001,1\n";
  const ValidationReport report =
      ValidateDatasetImage(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "csv");
  EXPECT_FALSE(report.ok);
  EXPECT_TRUE(AnyContains(report.problems, "cannot open as an HDF5 file")) << report.Summary();
  EXPECT_FALSE(ValidateDataset(Path("missing.h5")).ok);
}

}  // namespace
}  // namespace dsag::formats
