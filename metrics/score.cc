#include "metrics/score.h"

#include <fmt/core.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "core/checksum.h"
#include "core/error.h"
#include "core/resample.h"
#include "metrics/diversity.h"
#include "metrics/frechet.h"

namespace dsag::metrics {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Rows `rows` of a side's joints as float64 (N, T*D).
RowMatrix GatherJoints(const ScoreSide& side, const std::vector<int64_t>& rows) {
  const int64_t width = side.frames * side.dim;
  RowMatrix out(static_cast<Eigen::Index>(rows.size()), width);
  for (size_t k = 0; k < rows.size(); ++k) {
    const float* src = side.joints.data() + rows[k] * width;
    for (int64_t c = 0; c < width; ++c) out(static_cast<Eigen::Index>(k), c) = src[c];
  }
  return out;
}

RowMatrix GatherFeatures(const ScoreSide& side, const std::vector<int64_t>& rows) {
  RowMatrix out(static_cast<Eigen::Index>(rows.size()), side.feature_dim);
  for (size_t k = 0; k < rows.size(); ++k) {
    const float* src = side.features.data() + rows[k] * side.feature_dim;
    for (int64_t c = 0; c < side.feature_dim; ++c) out(static_cast<Eigen::Index>(k), c) = src[c];
  }
  return out;
}

// Share of `rows` whose logits' argmax (the first maximum) is the target.
double AccuracyOf(const ScoreSide& side, const std::vector<int64_t>& rows) {
  int64_t correct = 0;
  for (int64_t i : rows) {
    const float* l = side.logits.data() + i * side.num_logits;
    correct += static_cast<int>(std::max_element(l, l + side.num_logits) - l) == side.target[i];
  }
  return static_cast<double>(correct) / static_cast<double>(rows.size());
}

std::map<int, std::vector<int64_t>> RowsByClass(const ScoreSide& side) {
  std::map<int, std::vector<int64_t>> out;
  for (int64_t i = 0; i < side.n; ++i) out[side.classes[i]].push_back(i);
  return out;
}

// Diversity and multimodality with the classes renumbered 0..C'-1 (the
// reference needs every class 0..C-1 to occur).
DiversityResult DiversityOf(const ScoreSide& side, const std::vector<int64_t>& rows,
                            const ScoreOptions& o, uint32_t seed) {
  std::map<int, int64_t> compact;
  for (int64_t r : rows) compact.emplace(side.classes[r], 0);
  int64_t next = 0;
  for (auto& [c, k] : compact) k = next++;
  std::vector<int64_t> labels;
  labels.reserve(rows.size());
  for (int64_t r : rows) labels.push_back(compact[side.classes[r]]);
  DiversityOptions d;
  d.seed = seed;
  d.diversity_pairs = o.diversity_pairs;
  d.multimodality_pairs = o.multimodality_pairs;
  d.num_classes = next;
  return ComputeDiversity(GatherFeatures(side, rows), labels, d, side.name);
}

}  // namespace

void ScoreOptions::ApplyPreset(int per_class_override) {
  if (preset_name.empty()) {
    preset = Preset::kAll;
  } else if (preset_name == "ntu" || preset_name == "uestc") {
    preset = Preset::kPerClass;
    per_class = 300;
  } else if (preset_name == "humanact12" || preset_name == "h36m") {
    preset = Preset::kTestCounts;
  } else {
    throw core::UsageError("unknown --preset '" + preset_name +
                           "': expected ntu, uestc, humanact12 or h36m");
  }
  if (per_class_override > 0) {
    preset = Preset::kPerClass;
    per_class = per_class_override;
  }
}

std::string ScoreOptions::Check() const {
  if (repeats < 1 || repeats > 10000) return "--repeats must be in 1..10000";
  if (preset == Preset::kPerClass && per_class < 1) return "--per-class must be at least 1";
  if (frames < 0 || frames > (1 << 16)) return "--frames must be in 0..65536";
  if (diversity_pairs < 1 || multimodality_pairs < 1) return "diversity pairs must be >= 1";
  if (mmd_block < 8 || mmd_block > 4096) return "--block-size must be in 8..4096";
  return "";
}

std::vector<int> MapClasses(const std::vector<std::string>& set_names,
                            const std::vector<int>& set_ids,
                            const std::vector<std::string>& table_names,
                            const std::vector<int>& table_ids) {
  std::vector<int> out(set_names.size(), -1);
  for (size_t c = 0; c < set_names.size(); ++c) {
    const int id = c < set_ids.size() ? set_ids[c] : -1;
    for (size_t k = 0; k < table_names.size(); ++k) {
      const int tid = k < table_ids.size() ? table_ids[k] : -1;
      const bool same = id >= 0 && tid >= 0 ? id == tid : set_names[c] == table_names[k];
      if (same) {
        out[c] = static_cast<int>(k);
        break;
      }
    }
  }
  return out;
}

ScoreSide PrepareSide(const formats::MotionSet& set, int64_t frames, int actors,
                      LengthPolicy policy, const std::vector<int>& class_of_label,
                      const std::string& name, int first_actor) {
  if (frames < 1 || actors < 1 || first_actor < 0)
    throw core::UsageError("PrepareSide: frames and actors >= 1, first_actor >= 0");
  ScoreSide side;
  side.name = name;
  side.n = set.size();
  side.frames = frames;
  const int J = set.num_joints();
  const int64_t per_actor = static_cast<int64_t>(J) * 3;
  side.dim = actors * per_actor;
  side.classes.resize(side.n);
  for (int64_t i = 0; i < side.n; ++i) {
    const int label = set.label(i);
    const int c = label < static_cast<int>(class_of_label.size()) ? class_of_label[label] : -1;
    if (c < 0)
      throw core::InputError(
          set.Describe(), "labels",
          fmt::format("sequence {} has label {}{}, which is not a class of the real set", set.name(i),
                      label,
                      label < static_cast<int>(set.class_names().size())
                          ? " ('" + set.class_names()[label] + "')"
                          : std::string()));
    side.classes[i] = c;
  }
  side.joints.assign(static_cast<size_t>(side.n * frames * side.dim), 0.0f);
  const core::ResampleOptions linear;
  std::vector<uint64_t> raw(side.n);
  tbb::parallel_for(int64_t{0}, side.n, [&](int64_t i) {
    std::vector<float> buffer, in, out(static_cast<size_t>(frames * per_actor));
    const core::JointsView v = set.Joints(i, &buffer);
    if (v.joints != J)
      throw core::InputError(set.Describe(), "joints",
                             fmt::format("sequence {} has {} joints, expected {}", set.name(i),
                                         v.joints, J));
    const int shape[3] = {v.frames, v.actors, v.joints};
    raw[i] = core::Fnv1a64(core::Fnv1a64(core::kFnvOffset, shape, sizeof(shape)), v.data,
                           sizeof(float) * static_cast<size_t>(v.frames) * v.actors * v.joints * 3);
    if (v.actors < 1 || v.frames < 1)
      throw core::InputError(set.Describe(), "joints",
                             "sequence " + set.name(i) + " has no frames or no actor");
    in.resize(static_cast<size_t>(v.frames * per_actor));
    float* dst = side.joints.data() + i * frames * side.dim;
    for (int p = 0; p < actors; ++p) {
      const int src_actor = std::min(first_actor + p, v.actors - 1);
      for (int t = 0; t < v.frames; ++t)
        std::copy_n(v.data + (static_cast<int64_t>(t) * v.actors + src_actor) * per_actor,
                    per_actor, in.begin() + t * per_actor);
      if (policy == LengthPolicy::kResample) {
        core::ResampleValues(in.data(), v.frames, per_actor, frames, linear, out.data());
      } else {
        for (int64_t t = 0; t < frames; ++t)
          std::copy_n(in.begin() + std::min<int64_t>(t, v.frames - 1) * per_actor, per_actor,
                      out.begin() + t * per_actor);
      }
      for (int64_t t = 0; t < frames; ++t)
        std::copy_n(out.begin() + t * per_actor, per_actor, dst + t * side.dim + p * per_actor);
    }
  });
  uint64_t r = core::kFnvOffset;
  for (uint64_t x : raw) r = core::Fnv1a64(r, &x, sizeof(x));
  side.raw_checksum = core::FnvText(r);
  if (set.generated_replications() > 1) {
    side.replications = set.generated_replications();
    side.replication.resize(side.n);
    for (int64_t i = 0; i < side.n; ++i) side.replication[i] = set.generated_replication(i);
  }
  return side;
}

std::string ResolveClassTables(formats::MotionSet* real, formats::MotionSet* generated,
                               const std::vector<std::string>* clf_names,
                               const std::vector<int>* clf_ids, const std::string& clf_source) {
  std::string from;
  if (real->has_class_table()) {
    from = real->Describe();
  } else if (clf_names != nullptr) {
    real->AdoptClassTable(*clf_names, *clf_ids, "the classifier " + clf_source);
    from = "the classifier " + clf_source;
  } else if (generated->has_class_table()) {
    real->AdoptClassTable(generated->class_names(), generated->class_source_ids(),
                          generated->Describe());
    from = generated->Describe();
  } else {
    const int n = std::max(real->num_label_values(), generated->num_label_values());
    std::vector<std::string> names;
    for (int c = 0; c < n; ++c) names.push_back(std::to_string(c));
    real->AdoptClassTable(names, std::vector<int>(n, -1), "the label numbers");
    from = "the label numbers (no class names given)";
  }
  if (!generated->has_class_table())
    generated->AdoptClassTable(real->class_names(), real->class_source_ids(), from);
  return from;
}

double MedianSpreadMetres(const ScoreSide& side) {
  if (side.n == 0) return 0.0;
  const int64_t samples = std::min<int64_t>(side.n, 256);
  const int64_t points = side.dim / 3;
  std::vector<double> spreads;
  for (int64_t k = 0; k < samples; ++k) {
    const int64_t i = k * side.n / samples;
    double worst = 0.0;
    for (int64_t t = 0; t < side.frames; t += std::max<int64_t>(1, side.frames / 8)) {
      const float* f = side.joints.data() + (i * side.frames + t) * side.dim;
      double mean[3] = {0, 0, 0};
      for (int64_t j = 0; j < points; ++j)
        for (int a = 0; a < 3; ++a) mean[a] += f[j * 3 + a] / static_cast<double>(points);
      for (int64_t j = 0; j < points; ++j) {
        double d2 = 0;
        for (int a = 0; a < 3; ++a) d2 += (f[j * 3 + a] - mean[a]) * (f[j * 3 + a] - mean[a]);
        worst = std::max(worst, std::sqrt(d2));
      }
    }
    spreads.push_back(worst);
  }
  std::nth_element(spreads.begin(), spreads.begin() + spreads.size() / 2, spreads.end());
  return spreads[spreads.size() / 2];
}

void CheckUnits(const ScoreSide& real, const ScoreSide& generated) {
  const double r = MedianSpreadMetres(real), g = MedianSpreadMetres(generated);
  for (const auto* side : {&real, &generated}) {
    const double s = side == &real ? r : g;
    if (s > 20.0)
      throw core::InputError(
          side->name, "joints",
          fmt::format("joints spread {:.4g} units from their mean (median over sequences): that "
                      "is millimetres or centimetres, expected metres (about 0.5-1): NumPy joints "
                      "take --units auto|mm|cm, a dataset must be written in metres",
                      s));
  }
  if (r > 0 && g > 0 && (r / g > 20.0 || g / r > 20.0))
    throw core::InputError(generated.name, "joints",
                           fmt::format("joints spread {:.4g} against {:.4g} in {}: the two sets "
                                       "are in different units",
                                       g, r, real.name));
}

uint64_t DrawSeed(uint64_t seed, int replication) {
  return SplitMix64(SplitMix64(seed) ^ static_cast<uint64_t>(replication + 1));
}

int64_t UniformBelow(uint64_t n, std::mt19937_64& rng) {
  if (n <= 1) return 0;
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;  // reject the uneven tail
  uint64_t x;
  do x = rng();
  while (x >= limit);
  return static_cast<int64_t>(x % n);
}

std::vector<int64_t> DrawWithoutReplacement(const std::vector<int64_t>& items, int64_t k,
                                            std::mt19937_64& rng) {
  std::vector<int64_t> v = items;
  k = std::min<int64_t>(k, static_cast<int64_t>(v.size()));
  for (int64_t i = 0; i < k; ++i) {
    const int64_t j = i + UniformBelow(static_cast<uint64_t>(v.size() - i), rng);
    std::swap(v[i], v[j]);
  }
  v.resize(k);
  return v;
}

ScoreResult Score(const ScoreSide& real, const ScoreSide& generated,
                  const std::vector<std::string>& class_names, const ScoreOptions& o) {
  if (const std::string e = o.Check(); !e.empty()) throw core::UsageError(e);
  if (real.frames != generated.frames || real.dim != generated.dim)
    throw core::UsageError("Score: the sides differ in frames or values per frame");
  const bool features = !real.features.empty();
  if (features != !generated.features.empty() ||
      (features && real.feature_dim != generated.feature_dim))
    throw core::UsageError("Score: features on one side only, or of different widths");
  ScoreResult result;
  result.with_classifier = features;
  result.frames = real.frames;
  result.dim = real.dim;
  result.real_spread = MedianSpreadMetres(real);
  result.generated_spread = MedianSpreadMetres(generated);

  const auto real_rows = RowsByClass(real);
  const auto gen_rows = RowsByClass(generated);
  // A generated set of replications: replication r draws from its own rows.
  const int R = generated.replication.empty() ? 1 : generated.replications;
  std::vector<std::map<int, std::vector<int64_t>>> gen_groups;
  if (R > 1) {
    if (static_cast<int64_t>(generated.replication.size()) != generated.n)
      throw core::UsageError("Score: one replication number per generated row");
    if (o.repeats != R)
      throw core::UsageError(fmt::format(
          "{} holds {} replications (dsag generate --replications {}): score them with --repeats {}, "
          "not {}", generated.name, R, R, R, o.repeats));
    gen_groups.resize(R);
    for (int64_t i = 0; i < generated.n; ++i)
      gen_groups.at(generated.replication[i] - 1)[generated.classes[i]].push_back(i);
  }
  result.generated_replications = R;
  auto class_name = [&](int c) {
    return c < static_cast<int>(class_names.size()) ? "'" + class_names[c] + "'"
                                                    : std::to_string(c);
  };
  for (const auto& [c, rows] : gen_rows)
    if (!real_rows.count(c))
      throw core::InputError(generated.name, "labels",
                             fmt::format("class {} has {} generated samples but none in {}",
                                         class_name(c), rows.size(), real.name));
  bool whole = true;
  for (const auto& [c, rows] : real_rows) {
    auto g = gen_rows.find(c);
    if (g == gen_rows.end()) {
      if (o.preset == Preset::kAll) continue;  // scored on the classes generated
      throw core::InputError(generated.name, "labels",
                             fmt::format("class {} has no generated sample; preset {} needs {}",
                                         class_name(c), o.preset_name.empty() ? "(custom)"
                                                                              : o.preset_name,
                                         o.preset == Preset::kPerClass
                                             ? std::to_string(o.per_class)
                                             : std::to_string(rows.size())));
    }
    ClassCounts k;
    k.index = c;
    k.real = static_cast<int64_t>(rows.size());
    k.generated = static_cast<int64_t>(g->second.size());
    // What one replication may draw from: its own rows where the set holds
    // replications, each replication with the same count of the class.
    int64_t pool = k.generated;
    if (R > 1) {
      pool = static_cast<int64_t>(gen_groups[0][c].size());
      for (int q = 1; q < R; ++q)
        if (static_cast<int64_t>(gen_groups[q][c].size()) != pool)
          throw core::InputError(generated.name, "replication",
                                 fmt::format("class {} has {} samples in replication 1 but {} in "
                                             "replication {}: every replication must hold the same counts",
                                             class_name(c), pool, gen_groups[q][c].size(), q + 1));
    }
    k.drawn = o.preset == Preset::kAll        ? pool
              : o.preset == Preset::kPerClass ? o.per_class
                                              : k.real;
    if (k.drawn > pool)
      throw core::InputError(
          generated.name, "labels",
          fmt::format("class {} has {} generated samples{}; the protocol draws {} per replication "
                      "without replacement (generate more, or use --per-class)",
                      class_name(c), pool, R > 1 ? " per replication" : "", k.drawn));
    k.mmd_pairs = std::min(k.drawn, k.real);
    if (o.mmd_variant == MmdVariant::kSagcn && k.mmd_pairs < 2)
      throw core::InputError(generated.name, "labels",
                             fmt::format("class {}: the sagcn MMD needs 2 samples per class on "
                                         "each side, found {}",
                                         class_name(c), k.mmd_pairs));
    k.fid_rank_deficient = features && std::min(k.drawn, k.real) <= real.feature_dim;
    whole = whole && k.drawn == pool;
    result.classes.push_back(k);
  }
  if (result.classes.empty())
    throw core::InputError(generated.name, "labels", "no class is shared with " + real.name);
  result.draws_are_whole_set = whole;
  if (R > 1)
    result.notes.push_back(fmt::format(
        "the generated set holds {} replications: replication r draws from the generated "
        "replication r alone",
        R));
  else if (whole && o.repeats > 1)
    result.notes.push_back(
        "the generated set holds exactly the samples drawn per class: replications differ only "
        "through the MMD's real draws and the diversity/multimodality draws (for independent "
        "draws, generate more per class than are drawn, e.g. `dsag generate --per-class` above "
        "the preset's count)");
  if (!features)
    result.notes.push_back(
        "no classifier: MMD-A and MMD-S only (FID, diversity, multimodality and accuracy need "
        "a classifier of the sets' topology)");

  // Real rows of the classes scored, for FID's ground truth and DS/MS.
  std::vector<int64_t> real_scored;
  for (const ClassCounts& k : result.classes)
    for (int64_t r : real_rows.at(k.index)) real_scored.push_back(r);
  std::sort(real_scored.begin(), real_scored.end());
  result.real_scored = real_scored;

  GaussianStats real_stats;
  std::map<int, GaussianStats> real_class_stats;
  const FrechetOptions frechet;
  if (features) {
    const auto start = Clock::now();
    real_stats = ComputeGaussianStats(GatherFeatures(real, real_scored), real.name);
    for (const ClassCounts& k : result.classes)
      if (k.real >= 2 && k.drawn >= 2)
        real_class_stats[k.index] =
            ComputeGaussianStats(GatherFeatures(real, real_rows.at(k.index)), real.name);
    result.real_accuracy = AccuracyOf(real, real_scored);
    result.seconds_fid += Since(start);
  }

  MmdOptions mmd;
  mmd.variant = o.mmd_variant;
  mmd.block_size = o.mmd_block;
  mmd.max_per_class = INT32_MAX;
  ReplicationScores previous_mmd;
  std::vector<int64_t> previous_mmd_real, previous_mmd_gen;
  for (int r = 0; r < o.repeats; ++r) {
    std::mt19937_64 rng(DrawSeed(o.seed, r));
    ReplicationScores rep;
    std::vector<int64_t> gen_drawn, mmd_gen, mmd_real;
    for (const ClassCounts& k : result.classes) {
      const std::vector<int64_t>& pool = R > 1 ? gen_groups[r].at(k.index) : gen_rows.at(k.index);
      const std::vector<int64_t> g = DrawWithoutReplacement(pool, k.drawn, rng);
      const std::vector<int64_t> q =
          DrawWithoutReplacement(real_rows.at(k.index), k.mmd_pairs, rng);
      gen_drawn.insert(gen_drawn.end(), g.begin(), g.end());
      mmd_gen.insert(mmd_gen.end(), g.begin(), g.begin() + k.mmd_pairs);
      mmd_real.insert(mmd_real.end(), q.begin(), q.end());
    }
    {
      // The MMD is a function of the two sets of rows, not of their order:
      // sorted, a replication that draws the same rows as the previous one
      // (a generated set holding exactly the per-class count, real classes
      // smaller than it) reuses its result, bit for bit.
      std::sort(mmd_real.begin(), mmd_real.end());
      std::sort(mmd_gen.begin(), mmd_gen.end());
      if (r == 0 || mmd_real != previous_mmd_real || mmd_gen != previous_mmd_gen) {
        const auto start = Clock::now();
        std::vector<int64_t> real_labels, gen_labels;
        for (int64_t i : mmd_real) real_labels.push_back(real.classes[i]);
        for (int64_t i : mmd_gen) gen_labels.push_back(generated.classes[i]);
        const RowMatrix x = GatherJoints(real, mmd_real), y = GatherJoints(generated, mmd_gen);
        const MmdResult m = ComputeMmd({x, real.frames}, {y, generated.frames}, real_labels,
                                       gen_labels, mmd, real.name, generated.name);
        previous_mmd = ReplicationScores();
        previous_mmd.mmd_a = m.mmd_a;
        previous_mmd.mmd_s = m.mmd_s;
        previous_mmd.class_mmd_a.assign(class_names.size(), std::nullopt);
        for (const ClassMmd& c : m.classes)
          if (c.label >= 0 && c.label < static_cast<int64_t>(class_names.size()))
            previous_mmd.class_mmd_a[c.label] = c.mmd_a;
        previous_mmd_real = mmd_real;
        previous_mmd_gen = mmd_gen;
        ++result.mmd_computations;
        result.seconds_mmd += Since(start);
      }
      rep.mmd_a = previous_mmd.mmd_a;
      rep.mmd_s = previous_mmd.mmd_s;
      rep.class_mmd_a = previous_mmd.class_mmd_a;
    }
    if (features) {
      auto start = Clock::now();
      // Sample order does not change the statistics; sorted rows make them
      // bit-identical when two replications draw the same samples.
      std::vector<int64_t> sorted = gen_drawn;
      std::sort(sorted.begin(), sorted.end());
      const GaussianStats gen_stats =
          ComputeGaussianStats(GatherFeatures(generated, sorted), generated.name);
      rep.fid = FrechetDistance(real_stats, gen_stats, frechet, real.name, generated.name).fid;
      rep.class_fid.assign(class_names.size(), std::nullopt);
      for (const ClassCounts& k : result.classes) {
        if (!real_class_stats.count(k.index)) continue;
        std::vector<int64_t> rows;
        for (int64_t i : sorted)
          if (generated.classes[i] == k.index) rows.push_back(i);
        try {
          const GaussianStats s = ComputeGaussianStats(GatherFeatures(generated, rows), generated.name);
          rep.class_fid[k.index] =
              FrechetDistance(real_class_stats.at(k.index), s, frechet, real.name, generated.name)
                  .fid;
        } catch (const core::InputError&) {
          // A rank-deficient class whose product is too far from PSD: no value.
        }
      }
      rep.accuracy = AccuracyOf(generated, gen_drawn);
      rep.class_accuracy.assign(class_names.size(), std::nullopt);
      for (const ClassCounts& k : result.classes) {
        std::vector<int64_t> rows;
        for (int64_t i : gen_drawn)
          if (generated.classes[i] == k.index) rows.push_back(i);
        if (!rows.empty()) rep.class_accuracy[k.index] = AccuracyOf(generated, rows);
      }
      result.seconds_fid += Since(start);
      start = Clock::now();
      const uint32_t seed = static_cast<uint32_t>((o.seed + static_cast<uint64_t>(r)) & 0xffffffffu);
      const DiversityResult dg = DiversityOf(generated, gen_drawn, o, seed);
      const DiversityResult dr = DiversityOf(real, real_scored, o, seed);
      rep.diversity_gen = dg.diversity;
      rep.multimodality_gen = dg.multimodality;
      rep.diversity_real = dr.diversity;
      rep.multimodality_real = dr.multimodality;
      result.seconds_diversity += Since(start);
    }
    result.replications.push_back(std::move(rep));
    if (o.keep_draws) result.draws.push_back({gen_drawn, mmd_gen, mmd_real});
  }
  return result;
}

std::vector<MetricSummary> Summarize(const ScoreResult& result, IntervalRule rule) {
  std::vector<MetricSummary> out;
  auto add = [&](const std::string& name, auto get) {
    std::vector<double> values;
    for (const ReplicationScores& r : result.replications) {
      const std::optional<double> v = get(r);
      if (!v) return;
      values.push_back(*v);
    }
    out.push_back({name, SummarizeReplications(values, rule)});
  };
  using R = ReplicationScores;
  add("mmd_a", [](const R& r) { return std::optional<double>(r.mmd_a); });
  add("mmd_s", [](const R& r) { return std::optional<double>(r.mmd_s); });
  if (!result.with_classifier) return out;
  add("fid", [](const R& r) { return r.fid; });
  add("diversity", [](const R& r) {
    return std::optional<double>(std::abs(*r.diversity_gen - *r.diversity_real));
  });
  add("multimodality", [](const R& r) {
    return std::optional<double>(std::abs(*r.multimodality_gen - *r.multimodality_real));
  });
  add("accuracy", [](const R& r) { return r.accuracy; });
  add("diversity_gen", [](const R& r) { return r.diversity_gen; });
  add("diversity_real", [](const R& r) { return r.diversity_real; });
  add("multimodality_gen", [](const R& r) { return r.multimodality_gen; });
  add("multimodality_real", [](const R& r) { return r.multimodality_real; });
  return out;
}

}  // namespace dsag::metrics
