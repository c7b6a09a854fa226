// `dsag metrics score`: the paper's Table 2 row for a generated set against a
// real split (PROTOCOL.md §5, docs/METRICS.md). This file holds the protocol
// on prepared inputs (joints at the protocol's T, classifier features and
// logits); the command layer opens the sets and runs the classifier.
//
// Seed stream (docs/METRICS.md): replication r draws its per-class samples
// from std::mt19937_64(DrawSeed(seed, r)), class by class in table order
// (generated first, then the real rows of the MMD), and computes diversity and
// multimodality with NumPy's RandomState((seed + r) mod 2^32) on the generated
// and on the real features, so a run is reproducible and one replication can
// be recomputed alone.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "formats/motion_set.h"
#include "metrics/arrays.h"
#include "metrics/mmd.h"
#include "metrics/replication.h"

namespace dsag::metrics {

// How many generated samples of each class one replication draws.
enum class Preset {
  kAll,         // every generated sample (no preset)
  kPerClass,    // a fixed count per class: ntu and uestc (300), or --per-class
  kTestCounts,  // the real split's per-class counts: humanact12, h36m
};

struct ScoreOptions {
  std::string preset_name;  // "" (all), "ntu", "uestc", "humanact12", "h36m"
  Preset preset = Preset::kAll;
  int per_class = 0;  // kPerClass count (ntu/uestc: 300; --per-class overrides)
  int repeats = 20;
  uint64_t seed = 0;
  MmdVariant mmd_variant = MmdVariant::kDsag;
  LengthPolicy length = LengthPolicy::kPadLast;
  IntervalRule interval = IntervalRule::kStandardError;
  int frames = 0;  // the protocol's T; 0: the generated set's longest
  int diversity_pairs = 200;
  int multimodality_pairs = 20;
  int mmd_block = 128;
  bool keep_draws = false;  // fill ScoreResult::draws (for audits, --dump)

  // Sets preset/per_class from preset_name (and a --per-class override);
  // UsageError for an unknown name.
  void ApplyPreset(int per_class_override);
  std::string Check() const;
};

// One side brought to the protocol: joints at T frames with P actor slots in
// metres, class index in the common (real) class table, and, when a
// classifier is used, its features, logits and the output class of each
// row's label (-1: not a class of the classifier).
struct ScoreSide {
  std::string name;  // for messages and the report
  int64_t n = 0, frames = 0, dim = 0;  // dim = P * J * 3 values per frame
  std::vector<float> joints;           // n × frames × dim
  std::vector<int> classes;            // n, index into the common class table
  int64_t feature_dim = 0;
  std::vector<float> features;  // n × feature_dim (empty without a classifier)
  int num_logits = 0;
  std::vector<float> logits;  // n × num_logits
  std::vector<int> target;    // n, the classifier's output class of the label
  std::string raw_checksum;     // of every sequence's joints as read (before T and P)
  // A generated set of R > 1 replications (`dsag generate --replications R`):
  // each row's replication, 1..R; replication r of the score draws from the
  // rows of replication r + 1 alone. Empty (and R = 1) otherwise.
  std::vector<int> replication;
  int replications = 1;
};

// Brings `set`'s sequences to `frames` frames (policy) and `actors` slots (a
// one-actor sequence fills every slot, as DSAG duplicates it; extra actors are
// dropped); `class_of_label` maps the set's labels to the common table (-1:
// InputError naming the class). Slot p holds the sequence's actor
// first_actor + p (its last actor where it has fewer: `--actor 2` of a
// one-actor sequence is its only actor, as DSAG duplicates it). Parallel over
// sequences; the result does not depend on the thread count.
ScoreSide PrepareSide(const formats::MotionSet& set, int64_t frames, int actors,
                      LengthPolicy policy, const std::vector<int>& class_of_label,
                      const std::string& name, int first_actor = 0);

// One class table for a real and a generated set (docs/METRICS.md, "Class
// tables"): the real dataset's; else the classifier's (clf_names, when not
// null); else the generated dataset's; else the labels' numbers. NumPy sets
// adopt it. Returns where the table came from, for reports.
std::string ResolveClassTables(formats::MotionSet* real, formats::MotionSet* generated,
                               const std::vector<std::string>* clf_names = nullptr,
                               const std::vector<int>* clf_ids = nullptr,
                               const std::string& clf_source = "");

// The median over sequences (up to 256, evenly spaced) of the largest joint
// distance from the frame's mean joint: about 0.5-1 m for a person in metres.
double MedianSpreadMetres(const ScoreSide& side);
// InputError naming the side when the spread says millimetres or centimetres
// (above 20) or when the two sides differ by more than 20x.
void CheckUnits(const ScoreSide& real, const ScoreSide& generated);

// For each label of `set` the index of the same class in `table` (by source
// id, by name where an id is unknown); -1 where none.
std::vector<int> MapClasses(const std::vector<std::string>& set_names,
                            const std::vector<int>& set_ids,
                            const std::vector<std::string>& table_names,
                            const std::vector<int>& table_ids);

// The sample generator of replication r (SplitMix64 of seed and r feeding a
// 64-bit Mersenne Twister), and a uniform integer in [0, n) from it by
// rejection (the same on every platform, unlike std::uniform_int_distribution).
uint64_t DrawSeed(uint64_t seed, int replication);
int64_t UniformBelow(uint64_t n, std::mt19937_64& rng);
// The first k of a Fisher-Yates shuffle of `items` (without replacement).
std::vector<int64_t> DrawWithoutReplacement(const std::vector<int64_t>& items, int64_t k,
                                            std::mt19937_64& rng);

struct ReplicationScores {
  double mmd_a = 0, mmd_s = 0;
  std::optional<double> fid;
  std::optional<double> diversity_gen, diversity_real, multimodality_gen, multimodality_real;
  std::optional<double> accuracy;
  std::vector<std::optional<double>> class_fid;  // per class of the common table
  std::vector<std::optional<double>> class_mmd_a;
  std::vector<std::optional<double>> class_accuracy;  // of the class's drawn generated rows
};

struct ClassCounts {
  int index = 0;  // common table
  int64_t real = 0, generated = 0;
  int64_t drawn = 0;      // generated samples per replication
  int64_t mmd_pairs = 0;  // rows per side in the MMD (the smaller count)
  bool fid_rank_deficient = false;  // fewer samples than feature dimensions
};

// The rows one replication used, as indices into each side, in draw order.
struct ReplicationDraws {
  std::vector<int64_t> generated;  // every drawn generated row (FID, DS/MS, accuracy)
  std::vector<int64_t> mmd_generated, mmd_real;  // the MMD's pairs, class by class
};

struct ScoreResult {
  std::vector<ReplicationScores> replications;
  std::vector<ReplicationDraws> draws;  // with options.keep_draws
  std::vector<int64_t> real_scored;     // real rows of the scored classes (FID truth, DS/MS)
  std::vector<ClassCounts> classes;  // the classes the score covers, in table order
  bool with_classifier = false;
  bool draws_are_whole_set = false;  // every replication uses all generated samples (of its own replication)
  int generated_replications = 1;    // R of a generated set of replications, else 1
  std::optional<double> real_accuracy;
  std::vector<std::string> notes;  // sentences for the report
  int64_t frames = 0, dim = 0;
  int mmd_computations = 0;  // replications whose MMD rows differed from the previous one's
  double real_spread = 0, generated_spread = 0;
  // Seconds spent per part.
  double seconds_mmd = 0, seconds_fid = 0, seconds_diversity = 0;
};

// Runs the protocol. `real` and `generated` come from PrepareSide with the
// same frames and dim; features either on both or on neither. InputError for
// too few generated samples of a class, a class on one side only, or a class
// with under two samples where MMD or FID needs two. A generated side of R > 1
// replications needs options.repeats == R (UsageError otherwise) and the same
// count of each class in every replication (InputError otherwise).
ScoreResult Score(const ScoreSide& real, const ScoreSide& generated,
                  const std::vector<std::string>& class_names, const ScoreOptions& options);

// Summaries over replications: name -> interval, for "mmd_a", "mmd_s",
// "fid", "diversity", "multimodality" (|gen - real|), "diversity_gen",
// "diversity_real", "multimodality_gen", "multimodality_real", "accuracy".
struct MetricSummary {
  std::string name;
  Interval interval;
};
std::vector<MetricSummary> Summarize(const ScoreResult& result, IntervalRule rule);

}  // namespace dsag::metrics
