// BABEL's action annotations of AMASS (PROTOCOL.md §7; the release's
// babel_v1.0_release/{train,val}.json), for `dsag import --source amass
// --labels DIR`.
//
// Each file is a JSON object of entries keyed by babel_sid, each with
// feat_p (the AMASS .npz path relative to the AMASS root), dur (seconds),
// seq_ann and frame_ann (null when absent). An annotation holds `labels`,
// each with act_cat (a list of action categories, or null), seg_id and, in
// frame_ann, start_t and end_t in seconds. As BABEL's own action-recognition
// data generation does, the segments are frame_ann's labels when frame_ann
// is given, else seq_ann's (each covering the whole sequence).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dsag::prep {

struct BabelSegment {
  std::string seg_id;
  std::vector<std::string> act_cats;  // Empty: the segment has no category.
  double start_t = 0, end_t = 0;      // Seconds.
};

struct BabelEntry {
  std::string sid;     // babel_sid (the object key).
  std::string feat_p;  // e.g. "CMU/CMU/02/02_04_poses.npz".
  double dur = 0;      // Seconds.
  bool frame_level = false;  // The segments come from frame_ann.
  std::vector<BabelSegment> segments;
  uint8_t split = 0;  // 0 train.json, 1 val.json.
};

// Parses one of BABEL's JSON files; `split` is stored in every entry.
// Throws core::InputError naming `source`, the entry and the field for
// anything that is not BABEL's layout (a missing feat_p or dur, an act_cat
// that is not a list of strings, start_t > end_t, non-finite times).
std::vector<BabelEntry> ParseBabelJson(const std::string& text, const std::string& source,
                                       uint8_t split);

// train.json (split 0) and val.json (split 1) of a babel_v1.0_release
// folder, whichever exist (at least one); entries of train first.
std::vector<BabelEntry> ReadBabelFolder(const std::string& folder);

// BABEL's 150 action categories, most frequent first: the order of its
// action_recognition/data/action_label_2_idx.json, whose first 60 and 120
// are the BABEL-60 and BABEL-120 action-recognition subsets.
const std::vector<std::string>& BabelActionCategories();

}  // namespace dsag::prep
