// Every option's help shows its real default: the numbers `--help` prints are
// the defaults of the option structs the commands fill, and a value option
// without a shown default says in its text what leaving it out means.
#include <gtest/gtest.h>

#include <map>
#include <sstream>

#include "metrics/diversity.h"
#include "metrics/frechet.h"
#include "metrics/mmd.h"
#include "metrics/score.h"
#include "synth/corpus.h"
#include "tests/cli/run_dsag.h"

namespace dsag::testing {
namespace {

struct HelpOption {
  std::string type;           // INT, FLOAT, TEXT, ... ("" for a flag)
  std::string default_value;  // what follows '=' ("" when none is shown)
  std::string text;           // the description
  bool required = false;
};

// The options of `dsag <command> --help`, by every long name.
std::map<std::string, HelpOption> ParseHelp(const std::vector<std::string>& command) {
  std::vector<std::string> args = command;
  args.push_back("--help");
  const CommandResult r = RunDsag(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::map<std::string, HelpOption> out;
  std::istringstream in(r.out);
  std::string line;
  std::vector<std::string> last;  // the names of the option being read
  // "  --name[,--alias] TYPE[:...][=default] [REQUIRED]   text": the head
  // ends at the first two spaces; the text may be on the next line.
  while (std::getline(in, line)) {
    if (line.rfind("  -", 0) == 0) {
      const size_t gap = line.find("  ", 2);
      const std::string head = line.substr(2, gap == std::string::npos ? std::string::npos : gap - 2);
      HelpOption o;
      o.text = gap == std::string::npos ? "" : line.substr(line.find_first_not_of(' ', gap));
      const size_t space = head.find(' ');
      const std::string names_part = head.substr(0, space);
      std::string rest = space == std::string::npos ? "" : head.substr(space + 1);
      if (const size_t r = rest.find(" REQUIRED"); r != std::string::npos) {
        o.required = true;
        rest = rest.substr(0, r);
      }
      o.type = rest.substr(0, rest.find_first_of(": ="));
      if (const size_t eq = rest.rfind('='); eq != std::string::npos) o.default_value = rest.substr(eq + 1);
      std::stringstream names_text(names_part);
      std::string name;
      last.clear();
      while (std::getline(names_text, name, ','))
        if (name.rfind("--", 0) == 0) {
          out[name] = o;
          last.push_back(name);
        }
    } else if (!last.empty() && line.rfind("      ", 0) == 0) {
      for (const std::string& name : last) out[name].text += line.substr(line.find_first_not_of(' '));
    } else {
      last.clear();
    }
  }
  return out;
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

TEST(HelpTest, ShownDefaultsAreTheOptionStructsDefaults) {
  const synth::SynthCorpusOptions corpus;
  const auto synth = ParseHelp({"synth"});
  EXPECT_EQ(synth.at("--classes").default_value, std::to_string(corpus.classes));
  EXPECT_EQ(synth.at("--per-class").default_value, std::to_string(corpus.per_class));
  EXPECT_EQ(synth.at("--seed").default_value, std::to_string(corpus.seed));

  const metrics::MmdOptions mmd_options;
  const auto mmd = ParseHelp({"metrics", "mmd"});
  EXPECT_EQ(mmd.at("--block-size").default_value, std::to_string(mmd_options.block_size));
  EXPECT_EQ(mmd.at("--max-per-class").default_value, std::to_string(mmd_options.max_per_class));
  EXPECT_EQ(mmd.at("--variant").default_value, metrics::MmdVariantName(mmd_options.variant));

  const metrics::FrechetOptions fid_options;
  EXPECT_EQ(Num(std::stod(ParseHelp({"metrics", "fid"}).at("--eps").default_value)),
            Num(fid_options.eps));

  const metrics::DiversityOptions div_options;
  const auto div = ParseHelp({"metrics", "diversity"});
  EXPECT_EQ(div.at("--seed").default_value, std::to_string(div_options.seed));
  EXPECT_EQ(div.at("--diversity-pairs").default_value, std::to_string(div_options.diversity_pairs));
  EXPECT_EQ(div.at("--multimodality-pairs").default_value,
            std::to_string(div_options.multimodality_pairs));

  const metrics::ScoreOptions score_options;
  const auto score = ParseHelp({"metrics", "score"});
  EXPECT_EQ(score.at("--repeats").default_value, std::to_string(score_options.repeats));
  EXPECT_EQ(score.at("--seed").default_value, std::to_string(score_options.seed));
  EXPECT_EQ(score.at("--frames").default_value, std::to_string(score_options.frames));
  EXPECT_EQ(score.at("--block-size").default_value, std::to_string(score_options.mmd_block));

  // demo's corpus defaults depend on --quick: the help states both rather
  // than showing --quick's 8 x 6 as every run's (a full demo is 6 x 40).
  const auto demo = ParseHelp({"demo"});
  EXPECT_EQ(demo.at("--classes").default_value, "");
  EXPECT_NE(demo.at("--classes").text.find("default 6; with --quick 8"), std::string::npos);
  EXPECT_EQ(demo.at("--per-class").default_value, "");
  EXPECT_NE(demo.at("--per-class").text.find("default 40; with --quick 6"), std::string::npos);
}

// A numeric option that shows no default must say what leaving it out does.
TEST(HelpTest, EveryNumericOptionShowsADefaultOrSaysWhatNoneMeans) {
  const std::vector<std::vector<std::string>> commands = {
      {"synth"}, {"prep"}, {"merge"}, {"refine"}, {"compare"}, {"inspect"}, {"validate"},
      {"topology"}, {"render"}, {"export"}, {"import"}, {"metrics", "mmd"}, {"metrics", "fid"},
      {"metrics", "diversity"}, {"metrics", "score"}, {"metrics", "table"}, {"demo"},
      {"classifier", "describe"}, {"classifier", "train"}, {"classifier", "eval"},
      {"classifier", "features"}, {"train"}, {"generate"}};
  for (const auto& command : commands) {
    std::string what;
    for (const auto& c : command) what += c + " ";
    const auto options = ParseHelp(command);
    EXPECT_FALSE(options.empty()) << what;
    for (const auto& [name, o] : options) {
      if ((o.type != "INT" && o.type != "FLOAT" && o.type != "UINT") || o.required) continue;
      EXPECT_TRUE(!o.default_value.empty() || o.text.find("default") != std::string::npos)
          << what << name << ": no default shown and none described (" << o.text << ")";
    }
  }
}

}  // namespace
}  // namespace dsag::testing
