// dsag metrics score | table (docs/METRICS.md): the paper's Table 2 row for
// a generated set and the table over many runs. metrics/score.h holds the
// protocol; this layer opens the inputs, runs the classifier (only where the
// executable links libtorch), caches the real features and writes the files.
#pragma once

#include <string>
#include <vector>

#include "cli/canonical_options.h"
#include "formats/motion_set.h"
#include "metrics/score.h"
#include "metrics/score_report.h"

namespace dsag::cli {

struct ScoreCommand {
  formats::MotionSpec real, generated;
  std::string real_split;  // text of --split
  std::string classifier;  // clf.pt (sidecar beside it)
  std::string extractor;   // a TorchScript model.pt (model.json beside it), instead of --classifier
  std::string out;
  std::string preset;
  int per_class = 0;
  metrics::ScoreOptions options;
  CanonicalOptions canonical;  // --up, --units of NumPy sets
  bool repeats_given = false;  // --repeats on the command line (else a generated set's R, or 20)
  std::string mmd_variant = "dsag", length = "", interval = "standard_error";
  std::string baseline;
  double tolerance = 0.05;  // --tolerance 5% or 0.05
  double tolerance_abs = -1;
  std::string cache;  // "" : the user's cache folder
  bool no_cache = false;
  bool json = false;
  bool quiet = false;  // -q: no summary on stderr (warnings and errors only)
  std::string save_real;  // .npz of what a later score needs of the real side
  std::string dump;  // folder for the prepared arrays, features and draws (audits)
  std::string command_line;
};

// Parses "5%" or "0.05" (UsageError otherwise).
double ParseTolerance(const std::string& text);

// Exit 0, or 3 when the baseline gate finds a regression.
int RunScore(const ScoreCommand& command);

struct TableCommand {
  std::vector<std::string> runs;  // metrics.json files or folders holding one
  std::string format = "markdown";
};
int RunTable(const TableCommand& command);

}  // namespace dsag::cli
