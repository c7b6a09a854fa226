#include "prep/ntu.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "prep/default_config.h"
#include "prep/pipeline.h"
#include "tests/support/test_files.h"

namespace dsag::prep {
namespace {

TEST(NtuNameTest, ParsesTheFiveIdsAndIgnoresASuffix) {
  const auto n = ParseNtuName("S017C003P020R002A060_rgb");
  ASSERT_TRUE(n);
  EXPECT_EQ(n->setup, 17);
  EXPECT_EQ(n->camera, 3);
  EXPECT_EQ(n->performer, 20);
  EXPECT_EQ(n->replication, 2);
  EXPECT_EQ(n->action, 60);
  EXPECT_EQ(FormatNtuName(*n), "S017C003P020R002A060");
}

ClassTable ConfigTable() {
  ClassTable t;
  t.classes = {{1, "drink water", 1, false, true, ""},
               {2, "eat meal", 1, false, false, "dropped"},
               {58, "handshake", 2, true, true, ""}};
  return t;
}

TEST(ManifestClassTableTest, TheCorpusNamesAndLabelsWithTheConfigsFlagsByID) {
  const std::string csv =
      "name,label,class_name,source_id,actors\n"
      "S001C001P001R001A058,2,shake_hands,58,2\n"
      "S001C001P001R001A001,0,wave,1,1\n"
      "S002C001P001R001A002,1,nibble,2,1\n"
      "S003C001P001R001A099,3,new_one,99,2\n";
  const auto t = ManifestClassTable(ParseManifest(csv, "m.csv"), ConfigTable(), "m.csv");
  ASSERT_TRUE(t);
  ASSERT_EQ(t->Labelled().size(), 4u);
  EXPECT_EQ(t->Labelled()[2]->name, "shake_hands");
  EXPECT_EQ(t->Labelled()[2]->actors, 2);
  EXPECT_TRUE(t->Labelled()[2]->contact);
  EXPECT_EQ(t->Labelled()[3]->actors, 2);  // the manifest's, for an id the config lacks
  // The config drops id 2: its label stays taken, its sequences are not kept.
  EXPECT_EQ(t->LabelOf(1), 0);
  EXPECT_EQ(t->LabelOf(2), -1);
  EXPECT_EQ(t->LabelOf(58), 2);
  EXPECT_EQ(t->LabelOf(99), 3);
  EXPECT_EQ(t->LabelOf(7), -2);
}

TEST(ManifestClassTableTest, NotATableOrAnInconsistentOne) {
  // Without labels (an ordinary manifest): not a class table.
  EXPECT_FALSE(ManifestClassTable(ParseManifest("name,source_id\nA,1\n", "m.csv"), ConfigTable(),
                                  "m.csv"));
  const auto error = [](const std::string& csv) {
    try {
      ManifestClassTable(ParseManifest(csv, "m.csv"), ConfigTable(), "m.csv");
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("name,label,class_name,source_id\nA,0,wave,1\nB,0,kick,2\n").find("line 3"),
            std::string::npos);
  EXPECT_NE(error("name,label,class_name,source_id\nA,0,wave,1\nB,2,kick,2\n").find("gaps"),
            std::string::npos);
  EXPECT_NE(error("name,label,class_name,source_id\nA,0,wave,1\nB,1,kick,1\n").find("two labels"),
            std::string::npos);
}

TEST(NtuNameTest, RejectsWhatIsNotAnNtuName) {
  for (const char* bad : {"", "S017C003P020R002A06", "s017C003P020R002A060", "S017X003P020R002A060",
                          "S017C003P020R002A06x", "S017C003P020R002A0601", "video_0001"})
    EXPECT_FALSE(ParseNtuName(bad)) << bad;
}

TEST(NtuSplitsTest, FollowsTheOfficialProtocols) {
  // Performer 1 trains, 3 tests (cross-subject); even setups train (cross-setup).
  auto s = NtuSplits(2, 1, {"cross_subject", "cross_setup"});
  EXPECT_EQ(s.at("cross_subject"), 0);
  EXPECT_EQ(s.at("cross_setup"), 0);
  s = NtuSplits(5, 3, {"cross_subject", "cross_setup"});
  EXPECT_EQ(s.at("cross_subject"), 1);
  EXPECT_EQ(s.at("cross_setup"), 1);
  EXPECT_TRUE(NtuSplits(-1, -1, {"cross_subject", "cross_setup"}).empty());
  int train = 0;
  for (int p = 1; p <= 106; ++p) train += IsNtuTrainingPerformer(p);
  EXPECT_EQ(train, 53);
}

TEST(ClassTableTest, ShippedConfigKeeps104ClassesLikeThePaper) {
  PrepOptions options;
  formats::ConfigBinder binder;
  options.Bind(&binder);
  binder.LoadFile(testing::FixturePath("../../configs/ntu_xpose.yaml"));
  options.Finalize("ntu_xpose.yaml");
  EXPECT_EQ(options.Check(), "");
  const ClassTable& t = options.classes;
  ASSERT_EQ(t.classes.size(), 120u);
  const auto kept = t.Kept();
  ASSERT_EQ(kept.size(), 104u);
  int single = 0, two = 0;
  for (const ActionClass* c : kept) {
    (c->actors == 1 ? single : two) += 1;
    EXPECT_FALSE(c->contact) << c->name;
  }
  EXPECT_EQ(single, 94);
  EXPECT_EQ(two, 10);
  // Labels are contiguous in id order; contact classes are out.
  EXPECT_EQ(t.LabelOf(1), 0);
  EXPECT_EQ(t.LabelOf(49), 48);
  EXPECT_EQ(t.LabelOf(50), -1);   // punching: contact
  EXPECT_EQ(t.LabelOf(54), 49);   // point finger: kept
  EXPECT_EQ(t.LabelOf(58), -1);   // handshaking: contact
  EXPECT_EQ(t.LabelOf(121), -2);  // not a class
  EXPECT_EQ(t.LabelOfName("drink water"), 0);
  // The compiled-in default is the same file.
  PrepOptions built_in;
  formats::ConfigBinder b2;
  built_in.Bind(&b2);
  b2.LoadString(DefaultPrepConfig(), "built-in");
  built_in.Finalize("built-in");
  EXPECT_EQ(b2.Dump(), binder.Dump());
}

TEST(ClassTableTest, SelectAllKeepsEveryClass) {
  ClassTable t;
  t.Load({{{"id", "5"}, {"name", "a"}, {"keep", "false"}}, {{"id", "9"}, {"name", "b"}}}, "x");
  EXPECT_EQ(t.LabelOf(5), -1);
  EXPECT_EQ(t.LabelOf(9), 0);
  t.select = "all";
  EXPECT_EQ(t.LabelOf(5), 0);
  EXPECT_EQ(t.LabelOf(9), 1);
}

TEST(ClassTableTest, RejectsMalformedRowsNamingThem) {
  ClassTable t;
  auto message = [&](const formats::ConfigBinder::Table& rows) {
    try {
      t.Load(rows, "c.yaml");
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({{{"name", "x"}}}).find("classes[0].id"), std::string::npos);
  EXPECT_NE(message({{{"id", "x"}, {"name", "a"}}}).find("expected an integer"), std::string::npos);
  EXPECT_NE(message({{{"id", "1"}, {"name", "a"}}, {{"id", "1"}, {"name", "b"}}}).find("repeats"),
            std::string::npos);
  EXPECT_NE(message({{{"id", "1"}, {"name", "a"}, {"actors", "3"}}}).find("expected 1 or 2"),
            std::string::npos);
  EXPECT_NE(message({{{"id", "1"}, {"name", "a"}, {"colour", "red"}}}).find("unknown field"),
            std::string::npos);
}

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

TEST(ManifestTest, ReadsColumnsInAnyOrderWithQuotes) {
  testing::TempDir dir;
  WriteText(dir.File("m.csv"),
            "class_name,name,folder,performer,split_official\n"
            "\"wave, right\",clip_001,videos/001,7,train\n"
            "jump,S002C001P003R001A027,,,test\n");
  const auto rows = ReadManifest(dir.File("m.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].class_name, "wave, right");
  EXPECT_EQ(rows[0].folder, "videos/001");
  EXPECT_EQ(rows[0].performer, 7);
  EXPECT_EQ(rows[0].setup, -1);
  EXPECT_EQ(rows[0].splits.at("official"), 0);
  EXPECT_EQ(rows[1].folder, rows[1].name);  // Default folder: the name.
  EXPECT_EQ(rows[1].setup, 2);              // Ids from the NTU name.
  EXPECT_EQ(rows[1].performer, 3);
  EXPECT_EQ(rows[1].splits.at("official"), 1);
}

TEST(ManifestTest, NamesTheLineAndColumnOfABadRow) {
  testing::TempDir dir;
  auto message = [&](const std::string& text) {
    WriteText(dir.File("m.csv"), text);
    try {
      ReadManifest(dir.File("m.csv"));
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("folder,source_id\na,1\n").find("missing column 'name'"), std::string::npos);
  EXPECT_NE(message("name,setup\na,1\n").find("source_id or class_name"), std::string::npos);
  EXPECT_NE(message("name,source_id\na,1\nb\n").find("line 3"), std::string::npos);
  EXPECT_NE(message("name,source_id\na,x\n").find("expected an integer"), std::string::npos);
  EXPECT_NE(message("name,source_id\na,1\na,2\n").find("repeats"), std::string::npos);
  EXPECT_NE(message("name,source_id\n\"a,1\n").find("unterminated"), std::string::npos);
  EXPECT_NE(message("").find("empty manifest"), std::string::npos);
  EXPECT_NE(message("name,source_id,split_x\na,1,maybe\n").find("split_x"), std::string::npos);
}

}  // namespace
}  // namespace dsag::prep
