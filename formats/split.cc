#include "formats/split.h"

#include <set>

#include "core/error.h"

namespace dsag::formats {
namespace {

bool IsName(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  return true;
}

}  // namespace

std::string SplitSelector::ToString() const {
  switch (part) {
    case SplitPart::kTrain:
      return name + ":train";
    case SplitPart::kTest:
      return name + ":test";
    case SplitPart::kAll:
      break;
  }
  return name;
}

std::string CanonicalSplitName(const std::string& name) {
  if (name == "xsub") return "cross_subject";
  if (name == "xset" || name == "xsetup") return "cross_setup";
  if (name == "xview") return "cross_view";
  return name;
}

SplitSelector ParseSplit(const std::string& text, const std::string& option) {
  const auto bad = [&] {
    return core::UsageError(option + ": " + core::QuoteForError(text) +
                            " is not a split; expected NAME or NAME:train or NAME:test, NAME one "
                            "of xsub (cross_subject), xset (cross_setup), xview (cross_view) or a "
                            "stored split name ([a-z0-9_]+)");
  };
  SplitSelector s;
  std::string name = text;
  if (const size_t colon = text.find(':'); colon != std::string::npos) {
    name = text.substr(0, colon);
    const std::string part = text.substr(colon + 1);
    if (part == "train")
      s.part = SplitPart::kTrain;
    else if (part == "test")
      s.part = SplitPart::kTest;
    else
      throw bad();
  }
  if (!IsName(name)) throw bad();
  s.name = CanonicalSplitName(name);
  return s;
}

std::vector<int64_t> SelectSplit(const std::vector<core::Sequence>& sequences,
                                 const std::string& name, SplitPart part,
                                 const std::string& source) {
  std::vector<int64_t> out;
  bool present = false;
  std::set<std::string> available;
  for (size_t i = 0; i < sequences.size(); ++i) {
    for (const auto& [n, v] : sequences[i].splits) available.insert(n);
    const auto it = sequences[i].splits.find(name);
    if (it == sequences[i].splits.end()) continue;
    present = true;
    const int v = it->second;
    if (v != 0 && v != 1) continue;  // unassigned
    if (part == SplitPart::kAll || v == static_cast<int>(part)) out.push_back(i);
  }
  if (!present) {
    std::string list;
    for (const auto& n : available) list += (list.empty() ? "" : ", ") + n;
    throw core::InputError(source, "/sequences/split_" + name,
                           "no sequence carries split '" + name + "'; the file has " +
                               (list.empty() ? std::string("no split") : list));
  }
  return out;
}

}  // namespace dsag::formats
