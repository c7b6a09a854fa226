// One parser for the --split option of every command (classifier, metrics,
// train, generate, export): the stored split names and the short forms
// users type, optionally with a part.
//
//   cross_subject | xsub            -> split "cross_subject"
//   cross_setup   | xset | xsetup   -> split "cross_setup"
//   cross_view    | xview           -> split "cross_view"
//   any other [a-z0-9_]+ name       -> that stored split_<name> column
//   NAME:train | NAME:test          -> one part of it
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/sequence.h"

namespace dsag::formats {

enum class SplitPart { kAll = -1, kTrain = 0, kTest = 1 };

struct SplitSelector {
  std::string name;                 // stored name, e.g. "cross_subject"
  SplitPart part = SplitPart::kAll;  // what the text named; kAll when no ":part"

  // "cross_subject:test" (the canonical text).
  std::string ToString() const;
};

// Parses `text`; UsageError naming `option` (e.g. "--split") and the accepted
// forms for anything else.
SplitSelector ParseSplit(const std::string& text, const std::string& option = "--split");

// "cross_subject" for "xsub" and so on; other names unchanged.
std::string CanonicalSplitName(const std::string& name);

// Indices of the sequences in `part` of split `name` (kAll: train and test,
// not the unassigned ones). InputError naming `source` (the file) and the
// splits it has when no sequence carries the split.
std::vector<int64_t> SelectSplit(const std::vector<core::Sequence>& sequences,
                                 const std::string& name, SplitPart part,
                                 const std::string& source);

}  // namespace dsag::formats
