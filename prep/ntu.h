// NTU RGB+D 120 conventions (PROTOCOL.md §3) and the class table of a prep
// run: sample names, the official splits, and which action classes are kept
// under which contiguous label (configs/ntu_xpose.yaml).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/config.h"

namespace dsag::prep {

// The ids of an NTU sample name SsssCcccPpppRrrrAaaa.
struct NtuName {
  int setup = 0, camera = 0, performer = 0, replication = 0, action = 0;
};

// Parses a name that starts with SsssCcccPpppRrrrAaaa (anything after the 20
// characters, e.g. "_rgb", is ignored); nullopt when it does not.
std::optional<NtuName> ParseNtuName(std::string_view name);
std::string FormatNtuName(const NtuName& name);

// NTU RGB+D 120's cross-subject training performers.
bool IsNtuTrainingPerformer(int performer);

// The official splits of a sample: "cross_subject" (the training performers
// train) and "cross_setup" (even setups train), 0 train / 1 test; a split
// whose id is unknown (-1) is left out.
std::map<std::string, uint8_t> NtuSplits(int setup, int performer,
                                         const std::vector<std::string>& names);

// One action class of the source dataset.
struct ActionClass {
  int source_id = 0;  // e.g. the NTU action id (A in the name).
  std::string name;
  int actors = 1;        // People performing it (NTU: 2 for A050-A060, A106-A120).
  bool contact = false;  // The actors touch each other.
  bool keep = true;      // Part of the prep output.
  std::string note;      // Why it is kept or left out (the config's comment).
};

// The class table and the rule choosing the kept classes.
struct ClassTable {
  std::vector<ActionClass> classes;  // In label order for the kept ones.
  // "keep": the classes whose keep flag is set; "all": every class in the
  // table (e.g. to measure the contact filter on the contact classes too).
  std::string select = "keep";
  // Every class of the table has a label, its index (a corpus's own table,
  // ManifestClassTable); the keep rule then only rejects the sequences of a
  // class (class_not_kept), it never renumbers the others.
  bool label_every_class = false;

  // Reads the table from `rows` (the config's `classes` list: id, name,
  // actors, contact, keep, note); throws InputError naming `source` and the
  // row for a missing or malformed field or a repeated id.
  void Load(const formats::ConfigBinder::Table& rows, const std::string& source);

  std::string Check() const;

  // The kept classes in label order (their order in the table).
  std::vector<const ActionClass*> Kept() const;
  // The classes that have a label, in label order: Kept(), or every class
  // with label_every_class.
  std::vector<const ActionClass*> Labelled() const;
  // Label of source id `id`, -1 when the id is in the table but not kept,
  // -2 when it is not in the table.
  int LabelOf(int source_id) const;
  // The same by class name.
  int LabelOfName(const std::string& name) const;
  const ActionClass* Find(int source_id) const;
};

// A row of a --manifest CSV: which folder holds which sample, for datasets
// whose folder names are not NTU names. Columns (header line first; any
// order; extra columns are ignored, so the synth corpus's manifest.csv
// works as it is): folder (default: name), name (required), source_id or
// class_name (one of them), setup, camera, performer, replication
// (default -1, or the NTU name's ids when the name parses), split_<name>
// (0/1 or train/test); label and actors (optional, the synth corpus's: with
// class_name and source_id on every row they make the manifest a class
// table, see ManifestClassTable).
struct ManifestEntry {
  std::string folder;
  std::string name;
  int source_id = -1;  // -1: look the class up by class_name.
  std::string class_name;
  int setup = -1, camera = -1, performer = -1, replication = -1;
  std::map<std::string, uint8_t> splits;
  int label = -1;   // the corpus's label of the class (-1: not given)
  int actors = -1;  // people in the sample (-1: not given)
  int line = 0;     // 1-based line in the file, for messages.
};

// Reads a manifest; throws InputError naming the file, the line and the
// column for a malformed row, a missing column or a repeated folder/name.
std::vector<ManifestEntry> ReadManifest(const std::string& path);
// The same on the file's text; `source` names it in errors.
std::vector<ManifestEntry> ParseManifest(const std::string& text, const std::string& source);

// One class table for a corpus and its prep output (docs/PREP.md, "Class
// tables"): a manifest whose every row gives label, class_name and source_id
// (the synth corpus's manifest.csv) defines the classes, in label order, with
// its names and ids, so prep's output and the corpus's truth.h5 label alike.
// Each class keeps the config's actors, contact and keep flag for its id (the
// manifest's largest actors count, and kept, for an id the config lacks) and
// the config's classes_select; a class the rule leaves out keeps its label
// (label_every_class) and its sequences are rejected as class_not_kept.
// nullopt when the manifest is not such a table.
// InputError naming `source` and the line when one label has two names or
// ids, or the labels are not 0..C-1.
std::optional<ClassTable> ManifestClassTable(const std::vector<ManifestEntry>& entries,
                                             const ClassTable& config, const std::string& source);

// The manifest prep reads without --manifest: <in>/manifest.csv when it is a
// class table as above ("" otherwise).
std::string FindCorpusManifest(const std::string& input_root);

}  // namespace dsag::prep
