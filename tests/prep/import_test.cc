// dsag import's readers on files written by the real producers (NumPy's
// savez, Python's pickle, NTU's Kinect text layout; scripts/make_import_fixtures.py),
// against the values that script computes independently.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "formats/dataset.h"
#include "formats/npy.h"
#include "formats/pickle_reader.h"
#include "formats/pickle_writer.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "prep/babel.h"
#include "prep/import.h"
#include "prep/ntu_skeleton.h"
#include "prep/pipeline.h"
#include "prep/default_config.h"
#include "tests/support/test_files.h"

namespace dsag::testing {
namespace {

namespace fs = std::filesystem;

prep::ClassTable NtuTable() {
  prep::PrepOptions options;
  formats::ConfigBinder binder;
  options.Bind(&binder);
  binder.LoadString(prep::DefaultPrepConfig(), "built-in");
  options.Finalize("built-in");
  return options.classes;
}

core::Dataset Import(prep::ImportOptions options, const std::string& out,
                     prep::ImportReport* report = nullptr) {
  if (options.source == "ntu-kinect") options.ntu_classes = NtuTable();
  const prep::ImportReport r = prep::RunImport(options, out, core::Provenance());
  if (report) *report = r;
  return formats::ReadDataset(out);
}

const core::Sequence& Named(const core::Dataset& d, const std::string& name) {
  for (const auto& s : d.sequences)
    if (s.name == name) return s;
  throw std::runtime_error("no sequence " + name);
}

// Largest |a - b| over an actor's joints against expected (T, P, J, 3) slot p.
double MaxJointError(const core::Sequence& s, int p, const formats::NpyArray& expected) {
  const std::vector<double> e = expected.ToDouble();
  const int64_t T = expected.shape[0], P = expected.shape.size() == 4 ? expected.shape[1] : 1;
  const int64_t J = expected.shape[expected.shape.size() - 2];
  EXPECT_EQ(T, s.num_frames);
  double worst = 0;
  for (int64_t t = 0; t < T; ++t)
    for (int64_t j = 0; j < J; ++j)
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, std::abs(static_cast<double>(s.actors[p].joints[(t * J + j) * 3 + c]) -
                                         e[((t * P + p) * J + j) * 3 + c]));
  return worst;
}

TEST(NtuKinectImport, MatchesTheBodiesAndCoordinatesNumpyComputes) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "ntu-kinect";
  o.in = FixturePath("import/ntu");
  prep::ImportReport report;
  const core::Dataset d = Import(o, dir.File("ntu.h5"), &report);
  const auto expected = formats::ReadNpz(FixturePath("import/ntu_expected.npz"));
  EXPECT_EQ(d.skeleton.Id(), "ntu25");
  ASSERT_EQ(d.sequences.size(), 2u);
  for (const std::string stem : {"S001C002P003R001A050", "S017C001P008R002A001"}) {
    const core::Sequence& s = Named(d, stem);
    const auto& joints = expected.at(stem + "_joints");
    ASSERT_EQ(static_cast<int64_t>(s.actors.size()), joints.shape[1]) << stem;
    const std::vector<int64_t> valid = expected.at(stem + "_valid").ToInt64();
    for (size_t p = 0; p < s.actors.size(); ++p) {
      EXPECT_LT(MaxJointError(s, static_cast<int>(p), joints), 1e-6) << stem << " actor " << p;
      for (int t = 0; t < s.num_frames; ++t)
        EXPECT_EQ(s.actors[p].valid[t], valid[t * s.actors.size() + p]) << stem << " t " << t;
      // The root is SpineBase.
      EXPECT_EQ(s.actors[p].root[0], s.actors[p].joints[0]);
    }
    EXPECT_EQ(s.fps, 30.0);
  }
  // The mutual class has both actors; A001 keeps the energetic body, which
  // appears at frame 2: frames 2..19 less the two empty ones.
  const core::Sequence& a050 = Named(d, "S001C002P003R001A050");
  EXPECT_EQ(a050.num_frames, 16);
  EXPECT_EQ(Named(d, "S017C001P008R002A001").num_frames, 16);
  EXPECT_EQ(Named(d, "S017C001P008R002A001").actors.size(), 1u);
  // NTU ids, names and the three official splits.
  EXPECT_EQ(a050.setup, 1);
  EXPECT_EQ(a050.camera, 2);
  EXPECT_EQ(a050.performer, 3);
  EXPECT_EQ(a050.splits.at("cross_subject"), 1);  // performer 3 is not a training one
  EXPECT_EQ(Named(d, "S017C001P008R002A001").splits.at("cross_subject"), 0);  // 8 is
  EXPECT_EQ(a050.splits.at("cross_setup"), 1);    // odd setups test
  EXPECT_EQ(a050.splits.at("cross_view"), 0);     // camera 2 trains
  EXPECT_EQ(Named(d, "S017C001P008R002A001").splits.at("cross_view"), 1);
  ASSERT_EQ(d.class_names.size(), 2u);  // the classes present, in id order
  EXPECT_EQ(d.class_names[0], "drink water");
  EXPECT_EQ(d.class_source_ids[1], 50);
  EXPECT_EQ(a050.label, 1);
  // The empty file is a reject, not a silent gap.
  ASSERT_EQ(d.rejects.size(), 1u);
  EXPECT_EQ(d.rejects[0].name, "S002C003P004R001A002");
  EXPECT_EQ(d.rejects[0].reason, "no_frames");
  EXPECT_EQ(d.provenance.source, "ntu-kinect");
  EXPECT_EQ(report.up, "y");
  // Bone lengths of the positions-only rest skeleton: the median length.
  const auto& a = a050.actors[0];
  const float dy = a.joints[1 * 3 + 1] - a.joints[0 * 3 + 1];
  EXPECT_NEAR(std::hypot(a.rest_offsets[3], a.rest_offsets[4], a.rest_offsets[5]), dy, 1e-5);
}

TEST(NtuKinectImport, TooFewBodiesForTheClassIsAMissingActorReject) {
  TempDir dir;
  fs::create_directories(dir.File("in"));
  // A050 (two actors) with one body only.
  std::string text = "12\n";
  for (int t = 0; t < 12; ++t) {
    text += "1\n7 0 1 1 1 1 0 0 0 2\n25\n";
    for (int j = 0; j < 25; ++j)
      text += std::to_string(0.01 * j) + " " + std::to_string(0.1 * j + 0.01 * t) + " 3 0 0 0 0 1 0 0 0 2\n";
  }
  std::ofstream(dir.File("in/S001C001P001R001A050.skeleton")) << text;
  std::ofstream(dir.File("in/notantuname.skeleton")) << text;
  std::ofstream(dir.File("in/S001C001P001R001A003.skeleton")) << text.substr(0, text.size() / 2);
  prep::ImportOptions o;
  o.source = "ntu-kinect";
  o.in = dir.File("in");
  const core::Dataset d = Import(o, dir.File("out.h5"));
  EXPECT_TRUE(d.sequences.empty());
  ASSERT_EQ(d.rejects.size(), 3u);
  std::map<std::string, std::string> reasons;
  for (const auto& r : d.rejects) reasons[r.name] = r.reason + ": " + r.detail;
  EXPECT_EQ(reasons.at("S001C001P001R001A050").rfind("missing_actor", 0), 0u) << reasons.at("S001C001P001R001A050");
  EXPECT_EQ(reasons.at("notantuname").rfind("bad_name", 0), 0u);
  // The truncated file: unreadable, naming the file and the line.
  const std::string& cut = reasons.at("S001C001P001R001A003.skeleton");
  EXPECT_EQ(cut.rfind("unreadable", 0), 0u) << cut;
  EXPECT_NE(cut.find("S001C001P001R001A003.skeleton: line "), std::string::npos) << cut;
}

TEST(KinectSkeletonParser, RefusesWhatIsNotTheFormatNamingTheLine) {
  auto error = [](const std::string& text) {
    try {
      prep::ParseKinectSkeleton(text, "f.skeleton");
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(prep::ParseKinectSkeleton("0\n", "f").frames.size(), 0u);
  EXPECT_EQ(prep::ParseKinectSkeleton("2\r\n0\r\n0\r\n", "f").frames.size(), 2u);
  EXPECT_NE(error("999999999\n0\n").find("line 1: frame count 999999999 does not fit"), std::string::npos);
  EXPECT_NE(error("1\n7\n").find("body count 7 of frame 1"), std::string::npos);
  EXPECT_NE(error("1\n1\n5 0 0 0 0 0 0 0 0 2\n24\n").find("line 4: joint count 24"), std::string::npos);
  EXPECT_NE(error("1\n1\n5 0 0\n").find("line 3: expected a body line (10 values), found 3"),
            std::string::npos);
  EXPECT_NE(error("x\n").find("frame count: expected an integer, found 'x'"), std::string::npos);
  std::string body = "1\n1\n5 0 0 0 0 0 0 0 0 2\n25\n";
  for (int j = 0; j < 25; ++j) body += (j == 3 ? "nan" : "0.5") + std::string(" 1 2 0 0 0 0 1 0 0 0 2\n");
  EXPECT_NE(error(body).find("line 8: joint x y z: expected a finite number, found 'nan'"), std::string::npos);
  EXPECT_NE(error("0\n3\n").find("text after the last of the 0 frames"), std::string::npos);
  EXPECT_NE(error("").find("found the end of the file"), std::string::npos);
}

TEST(KinectBodySelection, RanksByMotionDropsShortBodiesKeepsTheLongestWhenAllAreShort) {
  prep::KinectSkeletonFile file;
  file.frames.resize(20);
  for (int t = 0; t < 20; ++t) {
    prep::KinectBody still{"still", 2, {}}, moving{"moving", 2, {}}, blip{"blip", 2, {}};
    for (int k = 0; k < 75; ++k) {
      still.xyz[k] = 0.001f * k;
      moving.xyz[k] = 0.001f * k + 0.05f * t;
      blip.xyz[k] = 5.0f * t;  // huge motion, but 3 frames
    }
    file.frames[t].bodies.push_back(still);
    if (t >= 4) file.frames[t].bodies.push_back(moving);
    if (t < 3) file.frames[t].bodies.push_back(blip);
  }
  prep::BodySelection s = prep::SelectBodies(file, 2);
  ASSERT_EQ(s.bodies.size(), 2u);
  EXPECT_EQ(s.bodies[0].body_id, "moving");
  EXPECT_EQ(s.bodies[1].body_id, "still");
  EXPECT_EQ(s.bodies[0].frames.front(), 4);
  EXPECT_EQ(s.tracked_bodies, 3);
  EXPECT_EQ(s.short_bodies, 1);
  EXPECT_EQ(prep::SelectBodies(file, 1).bodies.size(), 1u);
  // Every body short: the longest stays.
  file.frames.resize(3);
  s = prep::SelectBodies(file, 2);
  ASSERT_EQ(s.bodies.size(), 2u);  // still and blip, 3 frames each
  EXPECT_EQ(s.bodies[0].body_id, "blip");
}

TEST(AmassImport, SmplhAndSmplxFilesMatchNumpyFkWithTheBodyModel) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "amass";
  o.in = FixturePath("import/amass");
  o.body_model = FixturePath("body_model/tiny_smplx.npz");
  prep::ImportReport report;
  const core::Dataset d = Import(o, dir.File("amass.h5"), &report);
  const auto expected = formats::ReadNpz(FixturePath("import/amass_expected.npz"));
  ASSERT_EQ(d.sequences.size(), 2u);
  EXPECT_EQ(d.skeleton.Id(), "smplh52");
  EXPECT_LT(MaxJointError(Named(d, "CMU/01/01_01_poses"), 0, expected.at("CMU__01__01_01_poses")), 1e-5);
  EXPECT_LT(MaxJointError(Named(d, "KIT/3/walk_stageii"), 0, expected.at("KIT__3__walk_stageii")), 1e-5);
  EXPECT_EQ(Named(d, "CMU/01/01_01_poses").fps, 120.0);  // mocap_framerate
  EXPECT_EQ(Named(d, "KIT/3/walk_stageii").fps, 60.0);   // mocap_frame_rate
  // One class when no labels are given; the shape file is a reject.
  ASSERT_EQ(d.class_names, std::vector<std::string>{"unlabelled"});
  ASSERT_EQ(d.rejects.size(), 1u);
  EXPECT_EQ(d.rejects[0].name, "CMU/01/shape");
  EXPECT_EQ(d.rejects[0].reason, "no_poses");
  EXPECT_EQ(report.up, "z");
  EXPECT_NE(report.rest.find("tiny_smplx.npz"), std::string::npos);
}

TEST(AmassImport, ResamplesToFpsAndKeepsSmplx55WithJawAndEyes) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "amass";
  o.in = FixturePath("import/amass");
  o.fps = 30;
  const core::Dataset d = Import(o, dir.File("a30.h5"));
  EXPECT_EQ(Named(d, "CMU/01/01_01_poses").num_frames, 3);  // 12 frames at 120 fps
  EXPECT_EQ(Named(d, "KIT/3/walk_stageii").num_frames, 4);  // 8 at 60
  EXPECT_EQ(Named(d, "KIT/3/walk_stageii").fps, 30.0);
  o.fps = 0;
  o.topology = "smplx55";
  const core::Dataset x = Import(o, dir.File("x.h5"));
  EXPECT_EQ(x.skeleton.Id(), "smplx55");
  ASSERT_EQ(x.sequences.size(), 1u);  // the SMPL+H file has no jaw or eyes
  EXPECT_EQ(x.sequences[0].name, "KIT/3/walk_stageii");
  bool wrong_release = false;
  for (const auto& r : x.rejects) wrong_release = wrong_release || r.reason == "wrong_release";
  EXPECT_TRUE(wrong_release);
}

TEST(AmassImport, ManifestGivesNamesClassesAndSplitsAndRejectsWhatItLacks) {
  TempDir dir;
  std::ofstream(dir.File("m.csv")) << "folder,name,class_name,source_id,split_babel\n"
                                      "CMU/01/01_01_poses.npz,walk_01,walk,7,train\n"
                                      "KIT/3/walk_stageii,kick_01,kick,3,test\n"
                                      "KIT/9/gone,gone_01,kick,3,test\n";
  prep::ImportOptions o;
  o.source = "amass";
  o.in = FixturePath("import/amass");
  o.manifest = dir.File("m.csv");
  const core::Dataset d = Import(o, dir.File("m.h5"));
  ASSERT_EQ(d.class_names, (std::vector<std::string>{"kick", "walk"}));  // by source id
  EXPECT_EQ(d.class_source_ids, (std::vector<int>{3, 7}));
  EXPECT_EQ(Named(d, "walk_01").label, 1);
  EXPECT_EQ(Named(d, "walk_01").splits.at("babel"), 0);
  EXPECT_EQ(Named(d, "kick_01").splits.at("babel"), 1);
  std::map<std::string, std::string> reasons;
  for (const auto& r : d.rejects) reasons[r.name] = r.reason;
  EXPECT_EQ(reasons.at("gone_01"), "missing_input");
  EXPECT_EQ(reasons.at("CMU/01/shape"), "not_in_manifest");
}

TEST(AmassImport, BabelLabelsCutOneClipPerSegmentAndCategory) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "amass";
  o.in = FixturePath("import/amass");
  o.labels = FixturePath("import/babel");
  o.babel_classes = "babel120";
  const core::Dataset d = Import(o, dir.File("babel.h5"));
  ASSERT_EQ(d.class_names.size(), 120u);
  EXPECT_EQ(d.class_names[0], "walk");
  EXPECT_EQ(d.class_names[62], "clap");
  std::map<std::string, const core::Sequence*> by_name;
  for (const auto& s : d.sequences) by_name[s.name] = &s;
  ASSERT_EQ(by_name.size(), 4u);
  // 12 frames at 120 fps: walk 0-0.04 s is frames [0, 4); t pose and clap share [4, 12).
  const core::Sequence& walk = *by_name.at("CMU/01/01_01_poses/7001/0/walk");
  EXPECT_EQ(walk.num_frames, 4);
  EXPECT_EQ(d.class_names[walk.label], "walk");
  EXPECT_EQ(walk.splits.at("babel"), 0);
  EXPECT_EQ(by_name.at("CMU/01/01_01_poses/7001/1/t pose")->num_frames, 8);
  EXPECT_EQ(d.class_names[by_name.at("CMU/01/01_01_poses/7001/1/clap")->label], "clap");
  // The clip is the whole file's frames from its start.
  const core::Dataset whole = Import([&] {
    prep::ImportOptions w = o;
    w.labels = "";
    return w;
  }(), dir.File("whole.h5"));
  const core::Sequence& full = Named(whole, "CMU/01/01_01_poses");
  const auto& clip = by_name.at("CMU/01/01_01_poses/7001/1/clap")->actors[0];
  for (size_t k = 0; k < clip.joints.size(); ++k)
    ASSERT_EQ(clip.joints[k], full.actors[0].joints[4 * 52 * 3 + k]);
  // seq_ann covers the whole sequence; val.json is split 1.
  const core::Sequence& stand = *by_name.at("KIT/3/walk_stageii/7002/0/stand");
  EXPECT_EQ(stand.num_frames, 8);
  EXPECT_EQ(stand.splits.at("babel"), 1);
  std::map<std::string, std::string> reasons;
  for (const auto& r : d.rejects) reasons[r.name] = r.reason;
  EXPECT_EQ(reasons.at("CMU/01/01_01_poses/7001/3/jump"), "empty_segment");  // past the motion
  EXPECT_EQ(reasons.at("7003"), "missing_input");
  EXPECT_EQ(reasons.at("CMU/01/shape"), "not_in_babel");
  // BABEL-60 has no clap: that clip is a reject.
  o.babel_classes = "babel60";
  const core::Dataset d60 = Import(o, dir.File("babel60.h5"));
  EXPECT_EQ(d60.sequences.size(), 3u);
  bool clap = false;
  for (const auto& r : d60.rejects) clap = clap || (r.reason == "class_not_kept" && r.name.find("clap") != std::string::npos);
  EXPECT_TRUE(clap);
}

TEST(Babel, TheCategoryTableAndParserErrors) {
  ASSERT_EQ(prep::BabelActionCategories().size(), 150u);
  EXPECT_EQ(prep::BabelActionCategories()[59], "grab person / body part");
  EXPECT_EQ(prep::BabelActionCategories()[119], "slide");
  auto error = [](const std::string& text) {
    try {
      prep::ParseBabelJson(text, "train.json", 0);
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error("[1]").find("train.json: expected an object of entries"), std::string::npos);
  EXPECT_NE(error("{\"1\": {\"dur\": 1}}").find("['1']['feat_p']: missing"), std::string::npos);
  EXPECT_NE(error("{\"1\": {\"feat_p\": \"a.npz\", \"dur\": -1}}").find("['dur']: expected a time"),
            std::string::npos);
  EXPECT_NE(error("{\"1\": {\"feat_p\": \"a.npz\", \"dur\": 1, \"frame_ann\": {\"labels\": "
                  "[{\"act_cat\": [\"walk\"], \"start_t\": 0.5, \"end_t\": 0.2}]}}}")
                .find("end_t 0.2"),
            std::string::npos);
  EXPECT_NE(error("{\"1\": {\"feat_p\": \"a.npz\", \"dur\": 1, \"seq_ann\": {\"labels\": "
                  "[{\"act_cat\": \"walk\"}]}}}")
                .find("['act_cat']: expected a list"),
            std::string::npos);
  EXPECT_NE(error("{").find("not JSON"), std::string::npos);
}

TEST(HumanAct12Import, DetectsTheCameraFrameAndReproducesJoints3D) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "humanact12";
  o.in = FixturePath("import/humanact12poses.pkl");
  prep::ImportReport report;
  const core::Dataset d = Import(o, dir.File("ha.h5"), &report);
  EXPECT_EQ(report.up, "-y");  // ACTOR's joints3D are in a y-down camera frame
  const auto expected = formats::ReadNpz(FixturePath("import/humanact12_expected.npz"));
  ASSERT_EQ(d.sequences.size(), 3u);
  ASSERT_EQ(d.class_names.size(), 12u);
  EXPECT_EQ(d.class_names[8], "turn steering wheel");
  const std::vector<int> labels = {1, 4, 10}, frames = {14, 9, 11};
  for (int i = 0; i < 3; ++i) {
    const core::Sequence& s = d.sequences[i];
    EXPECT_EQ(s.name, "humanact12_0000" + std::to_string(i));
    EXPECT_EQ(s.label, labels[i]);
    EXPECT_EQ(s.num_frames, frames[i]);
    EXPECT_EQ(s.fps, 20.0);
    // FK of the poses with the rest skeleton read off joints3D gives joints3D.
    EXPECT_LT(MaxJointError(s, 0, expected.at("joints_" + std::to_string(i))), 1e-4) << i;
    EXPECT_LT(s.columns.at("filter_fk_error_m"), 1e-4);
  }
  // Given instead of detected: the same.
  o.up = "-y";
  EXPECT_EQ(Import(o, dir.File("ha2.h5")).sequences[1].actors[0].joints,
            d.sequences[1].actors[0].joints);
}

TEST(H36mImport, ReadsVideoPose3DsObjectArrayTurnsZUpAndLabelsTheActions) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "h36m";
  o.in = FixturePath("import/data_3d_h36m.npz");
  prep::ImportReport report;
  const core::Dataset d = Import(o, dir.File("h36m.h5"), &report);
  EXPECT_EQ(report.up, "z");
  EXPECT_EQ(d.skeleton.Id(), "h36m32");
  ASSERT_EQ(d.class_names.size(), 15u);
  const auto expected = formats::ReadNpz(FixturePath("import/h36m_expected.npz"));
  ASSERT_EQ(d.sequences.size(), 4u);
  for (const core::Sequence& s : d.sequences) {
    std::string key = s.name;
    key.replace(key.find('/'), 1, "__");
    EXPECT_EQ(MaxJointError(s, 0, expected.at(key)), 0.0) << s.name;  // a turn by axis swaps
    EXPECT_EQ(s.fps, 50.0);
  }
  EXPECT_EQ(d.class_names[Named(d, "S1/TakingPhoto").label], "Photo");
  EXPECT_EQ(d.class_names[Named(d, "S9/WalkDog 1").label], "WalkDog");
  EXPECT_EQ(d.class_names[Named(d, "S1/Directions 1").label], "Directions");
  EXPECT_EQ(Named(d, "S9/WalkDog 1").splits.at("cross_subject"), 1);
  EXPECT_EQ(Named(d, "S1/Walking").splits.at("cross_subject"), 0);
  EXPECT_EQ(Named(d, "S9/WalkDog 1").performer, 9);
  ASSERT_EQ(d.rejects.size(), 1u);
  EXPECT_EQ(d.rejects[0].name, "S11/Dance");
  EXPECT_EQ(d.rejects[0].reason, "unknown_class");
}

TEST(H36mImport, ObjectArraysAreReadOnlyWhereAskedFor) {
  // The same member through the readers that do not ask for object arrays.
  const std::vector<uint8_t> bytes = formats::ReadFileBytes(FixturePath("import/data_3d_h36m.npz"));
  try {
    formats::ParseNpzMember(bytes.data(), bytes.size(), "h36m.npz", "positions_3d");
    ADD_FAILURE() << "an object array was read as an array";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("object"), std::string::npos) << e.what();
  }
  const std::vector<uint8_t> npy =
      formats::ExtractNpzMember(bytes.data(), bytes.size(), "h36m.npz", "positions_3d");
  const formats::NpyObjectHeader header = formats::ParseNpyObjectHeader(npy.data(), npy.size(), "m");
  EXPECT_TRUE(header.shape.empty());
  try {
    formats::ParsePickle(npy.data() + header.data_offset, npy.size() - header.data_offset, "m");
    ADD_FAILURE() << "object arrays read without the option";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("object arrays (dtype 'O8') are not supported here"),
              std::string::npos)
        << e.what();
  }
  const formats::UnpickledValue v = formats::ParseNpyObjectArray(npy.data(), npy.size(), "m");
  ASSERT_EQ(v.kind(), formats::UnpickledValue::Kind::kDict);
  EXPECT_EQ(v.Find("S1")->Find("Walking")->array().shape, (std::vector<int64_t>{5, 32, 3}));
  // A numeric .npy is not an object array.
  const std::vector<uint8_t> plain = formats::SerializeNpy(formats::NpyArray::FromFloat({2}, {1, 2}));
  EXPECT_THROW(formats::ParseNpyObjectArray(plain.data(), plain.size(), "p"), core::InputError);
}

TEST(UestcImport, AppliesActorsViewNormalisationAndCameraTrajectory) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "uestc";
  o.in = FixturePath("import/uestc");
  prep::ImportReport report;
  const core::Dataset d = Import(o, dir.File("uestc.h5"), &report);
  EXPECT_EQ(report.up, "-y");  // VIBE's camera frame
  ASSERT_EQ(d.class_names.size(), 40u);
  EXPECT_EQ(d.class_names[5], "uestc action 5");
  ASSERT_EQ(d.sequences.size(), 2u);
  ASSERT_EQ(d.rejects.size(), 1u);
  EXPECT_EQ(d.rejects[0].name, "a12_d8_p002_c2_color");
  EXPECT_EQ(d.rejects[0].reason, "view_left_out");
  const auto expected = formats::ReadNpz(FixturePath("import/uestc_expected.npz"));
  for (const core::Sequence& s : d.sequences) {
    const std::vector<double> root = expected.at(s.name + "_root").ToDouble();
    const std::vector<double> orient = expected.at(s.name + "_orient").ToDouble();
    ASSERT_EQ(static_cast<size_t>(s.num_frames) * 3, root.size()) << s.name;
    for (size_t k = 0; k < root.size(); ++k) EXPECT_NEAR(s.actors[0].root[k], root[k], 1e-5) << s.name;
    for (int t = 0; t < s.num_frames; ++t) {
      float R[9];
      core::SixdToRotationMatrix(&s.actors[0].rotations_6d[static_cast<size_t>(t) * 24 * 6], R);
      for (int e = 0; e < 9; ++e) EXPECT_NEAR(R[e], orient[9 * t + e], 1e-5) << s.name << " t " << t;
    }
    EXPECT_EQ(s.fps, 30.0);
  }
  const core::Sequence& a = Named(d, "a0_d1_p001_c1_color");
  EXPECT_EQ(a.num_frames, 6);  // num_frames_min.txt cuts the 7 poses
  EXPECT_EQ(a.label, 0);
  EXPECT_EQ(a.performer, 1);
  EXPECT_EQ(a.splits.at("cross_subject"), 0);  // subject 1 trains
  const core::Sequence& b = Named(d, "a5_d3_p003_c2_color");
  EXPECT_EQ(b.splits.at("cross_subject"), 1);  // subject 3 tests
  EXPECT_EQ(b.camera, 3);
  EXPECT_EQ(b.setup, 2);
  // Without the normalisation: view 8 stays and side 2 is not turned.
  o.uestc_views = "keep";
  const core::Dataset k = Import(o, dir.File("keep.h5"));
  EXPECT_EQ(k.sequences.size(), 3u);
  EXPECT_NE(Named(k, "a5_d3_p003_c2_color").actors[0].rotations_6d[0], b.actors[0].rotations_6d[0]);
}

TEST(H36mTopology, ParentsAreVideoPose3DsAndTheTreeIsSound) {
  const core::Skeleton s = core::SkeletonFromId("h36m32");
  EXPECT_EQ(s.parents, (std::vector<int>{-1, 0,  1,  2,  3,  4,  0,  6,  7,  8,  9,  0,  11, 12, 13, 14,
                                         12, 16, 17, 18, 19, 20, 19, 22, 12, 24, 25, 26, 27, 28, 27, 30}));
  EXPECT_EQ(core::CheckSkeleton(s), "");
  EXPECT_TRUE(core::IsTopologicallyOrdered(s));
  EXPECT_EQ(s.body_joints.size() + s.hand_joints.size(), 32u);
  EXPECT_EQ(s.names[s.left_wrist], "left_wrist");
  EXPECT_THROW(core::RestOffsets(s), core::UsageError);
}

formats::PickleValue Floats(std::vector<int64_t> shape, float v) {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return formats::PickleValue::Array(formats::NpyArray::FromFloat(shape, std::vector<float>(n, v)));
}

TEST(HumanAct12Import, BadEntriesAreRejectsAndABadFileIsAnError) {
  TempDir dir;
  using formats::PickleValue;
  PickleValue poses = PickleValue::List(), joints = PickleValue::List(), y = PickleValue::List();
  poses.Append(Floats({5, 72}, 0.1f));  // entry 0: label 12 does not exist
  joints.Append(Floats({5, 24, 3}, 0.0f));
  y.Append(PickleValue::Int(12));
  poses.Append(Floats({5, 72}, 0.1f));  // entry 1: joints of another length
  joints.Append(Floats({4, 24, 3}, 0.0f));
  y.Append(PickleValue::Int(3));
  PickleValue root = PickleValue::Dict();
  root.Set(PickleValue::String("poses"), poses);
  root.Set(PickleValue::String("joints3D"), joints);
  root.Set(PickleValue::String("y"), y);
  formats::WriteJoblib(dir.File("bad.pkl"), root, formats::JoblibWriteOptions::PlainPickle());
  prep::ImportOptions o;
  o.source = "humanact12";
  o.in = dir.File("bad.pkl");
  o.up = "y";
  const core::Dataset d = Import(o, dir.File("bad.h5"));
  EXPECT_TRUE(d.sequences.empty());
  ASSERT_EQ(d.rejects.size(), 2u);
  EXPECT_EQ(d.rejects[0].reason, "unknown_class");
  EXPECT_EQ(d.rejects[1].reason, "unreadable");
  EXPECT_NE(d.rejects[1].detail.find("bad.pkl: ['joints3D'][1]"), std::string::npos) << d.rejects[1].detail;

  // Lists of different lengths: the whole file is wrong.
  PickleValue short_y = PickleValue::List();
  short_y.Append(PickleValue::Int(1));
  PickleValue root2 = PickleValue::Dict();
  root2.Set(PickleValue::String("poses"), poses);
  root2.Set(PickleValue::String("joints3D"), joints);
  root2.Set(PickleValue::String("y"), short_y);
  formats::WriteJoblib(dir.File("bad2.pkl"), root2, formats::JoblibWriteOptions::PlainPickle());
  o.in = dir.File("bad2.pkl");
  try {
    Import(o, dir.File("bad2.h5"));
    ADD_FAILURE() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad2.pkl: y: has 1 entries, 'poses' 2"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir.File("bad2.h5")));
}

TEST(Import, SameBytesWhateverTheThreadCount) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "amass";
  o.in = FixturePath("import/amass");
  o.fps = 30;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    Import(o, dir.File("one.h5"));
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    Import(o, dir.File("two.h5"));
  }
  EXPECT_EQ(Slurp(dir.File("one.h5")), Slurp(dir.File("two.h5")));
}

TEST(Import, RefineRefinesEachSequenceOnceThroughAJournalThatIsRemoved) {
  TempDir dir;
  prep::ImportOptions o;
  o.source = "amass";
  o.in = FixturePath("import/amass");
  o.fps = 30;
  o.refine = true;
  const core::Dataset d = Import(o, dir.File("refined.h5"));
  ASSERT_EQ(d.sequences.size(), 2u);
  for (const core::Sequence& s : d.sequences) {
    EXPECT_EQ(s.columns.at("refine_method"), 1.0) << s.name;  // ceres
    EXPECT_TRUE(s.columns.count("refine_p0_status")) << s.name;
    EXPECT_EQ(s.fps, 30.0);
  }
  EXPECT_FALSE(fs::exists(dir.File("refined.h5.import-journal")));
  // The same output as refining the imported file afterwards would give its frames.
  o.refine = false;
  const core::Dataset plain = Import(o, dir.File("plain.h5"));
  EXPECT_EQ(plain.sequences[0].num_frames, d.sequences[0].num_frames);
  EXPECT_FALSE(plain.sequences[0].columns.count("refine_method"));
  // HumanAct12 (smpl24, no fingers) refines too.
  prep::ImportOptions h;
  h.source = "humanact12";
  h.in = FixturePath("import/humanact12poses.pkl");
  h.refine = true;
  EXPECT_EQ(Import(h, dir.File("h.h5")).sequences.size(), 3u);
  // Positions-only sources cannot be refined.
  prep::ImportOptions n;
  n.source = "ntu-kinect";
  n.refine = true;
  EXPECT_NE(n.Check().find("--refine needs rotations"), std::string::npos);
}

TEST(Import, LinkedFoldersAreFollowedOnceAndAnEmptyFolderIsAnError) {
  TempDir dir;
  fs::create_directories(dir.File("in/a"));
  fs::copy_file(FixturePath("import/amass/CMU/01/01_01_poses.npz"), dir.File("in/a/x_poses.npz"));
  fs::create_directory_symlink("..", dir.File("in/a/loop"));              // a link loop
  fs::create_directory_symlink(dir.File("in/a"), dir.File("in/b"));       // a second way in
  fs::create_directories(dir.File("other"));
  fs::copy_file(FixturePath("import/amass/KIT/3/walk_stageii.npz"), dir.File("other/w_stageii.npz"));
  fs::create_directory_symlink(dir.File("other"), dir.File("in/c"));      // a linked corpus
  const std::vector<std::string> files = prep::ListFilesWithSuffix(dir.File("in"), ".npz");
  EXPECT_EQ(files, (std::vector<std::string>{"a/x_poses.npz", "c/w_stageii.npz"}));
  fs::create_directories(dir.File("empty"));
  try {
    prep::ListFilesWithSuffix(dir.File("empty"), ".npz");
    ADD_FAILURE() << "no error";
  } catch (const core::UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("no .npz file under"), std::string::npos) << e.what();
  }
}

TEST(Import, OptionsAreChecked) {
  prep::ImportOptions o;
  o.source = "h37m";
  EXPECT_NE(o.Check().find("source must be"), std::string::npos);
  o.source = "ntu-kinect";
  o.up = "z";
  EXPECT_NE(o.Check().find("fixed for --source ntu-kinect"), std::string::npos);
  o.up = "";
  o.body_model = "x.npz";
  EXPECT_NE(o.Check().find("body model is for --source amass"), std::string::npos);
  o.body_model = "";
  o.source_fps = 25;
  EXPECT_NE(o.Check().find("--source-fps is for --source humanact12"), std::string::npos);
}

}  // namespace
}  // namespace dsag::testing
