#include "prep/import.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include "core/canonical.h"
#include "core/error.h"
#include "core/kinematics.h"
#include "core/resample.h"
#include "core/rotation.h"
#include "core/text.h"
#include "formats/dataset.h"
#include "refine/refiner.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using core::UsageError;

ImportedItem ReadGuarded(const ImportSource& source, int64_t i) {
  try {
    return source.Read(i);
  } catch (const InputError& e) {
    ImportedItem item;
    item.rejects.push_back({core::EscapeInvalidUtf8(source.item_name(i)), "unreadable", e.what()});
    return item;
  } catch (const core::EnvironmentError&) {
    throw;  // A full disk or an I/O error is the machine's, not the item's.
  } catch (const std::exception& e) {
    ImportedItem item;
    item.rejects.push_back(
        {core::EscapeInvalidUtf8(source.item_name(i)), "internal_error", e.what()});
    return item;
  }
}

// The journal of a refining import: one small dataset file per item.
class ImportJournal {
 public:
  explicit ImportJournal(const std::string& out) : dir_(out + ".import-journal") {
    std::error_code ec;
    fs::remove_all(dir_, ec);
    fs::create_directories(dir_, ec);
    if (ec) core::ThrowSystemError(dir_, ec.value(), "creating the import journal");
  }
  ~ImportJournal() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string File(int64_t item) const { return (fs::path(dir_) / (std::to_string(item) + ".h5")).string(); }

 private:
  std::string dir_;
};

// Where sequence k of the output comes from.
struct Origin {
  int64_t item = 0;
  size_t index = 0;  // Within the item's sequences.
};

}  // namespace

const std::vector<std::string>& ImportSources() {
  static const std::vector<std::string> kSources = {"ntu-kinect", "amass", "humanact12", "h36m", "uestc"};
  return kSources;
}

std::string ImportOptions::Check() const {
  const auto& sources = ImportSources();
  if (std::find(sources.begin(), sources.end(), source) == sources.end())
    return "source must be ntu-kinect, amass, humanact12, h36m or uestc, got '" + source + "'";
  if (!(fps >= 0) || fps > 1000) return "fps must be 0 (the source's) or in (0, 1000]";
  if (!(source_fps >= 0) || source_fps > 1000) return "source_fps must be 0 or in (0, 1000]";
  if (source_fps > 0 && source != "humanact12" && source != "uestc")
    return "--source-fps is for --source humanact12 and uestc (the other sources carry their rate)";
  if (uestc_views != "front" && uestc_views != "keep")
    return "uestc views must be front or keep, got '" + uestc_views + "'";
  if (topology != "smplh52" && topology != "smplx55")
    return "topology must be smplh52 or smplx55, got '" + topology + "'";
  if (topology == "smplx55" && source != "amass") return "topology smplx55 is for --source amass";
  if (!body_model.empty() && source != "amass") return "a body model is for --source amass";
  if (!manifest.empty() && source != "amass") return "a manifest is for --source amass";
  if (!labels.empty() && source != "amass") return "BABEL labels are for --source amass";
  if (!labels.empty() && !manifest.empty()) return "give BABEL labels or a manifest, not both";
  if (babel_classes != "babel60" && babel_classes != "babel120" && babel_classes != "babel150")
    return "babel classes must be babel60, babel120 or babel150, got '" + babel_classes + "'";
  if (min_frames < 1) return "min_frames must be at least 1";
  if (refine && (source == "ntu-kinect" || source == "h36m"))
    return "--refine needs rotations: " + source + " gives joint positions only";
  if (refine) {
    const std::string r = refine_options.Check();
    if (!r.empty()) return "refine options: " + r;
  }
  if (!(up.empty() || up == "auto" || up == "y" || up == "-y" || up == "z" || up == "-z"))
    return "up must be auto, y, -y, z or -z, got '" + up + "'";
  if (source == "ntu-kinect" && !(up.empty() || up == "y"))
    return "--up is fixed for --source ntu-kinect (Kinect camera space is y up)";
  return "";
}

bool NeedsResampling(double from_fps, double fps) {
  return fps > 0 && std::abs(from_fps - fps) >= 1e-9 * fps;
}

int ResampledFrames(int num_frames, double from_fps, double fps) {
  if (!NeedsResampling(from_fps, fps)) return num_frames;
  return static_cast<int>(
      std::max<int64_t>(1, std::llround(static_cast<double>(num_frames) * fps / from_fps)));
}

void ResampleImported(const core::Skeleton& skeleton, bool has_rotations, double fps,
                      core::Sequence* sequence) {
  if (!NeedsResampling(sequence->fps, fps)) return;
  const int64_t t_out = ResampledFrames(sequence->num_frames, sequence->fps, fps);
  core::ResampleOptions options;  // slerp rotations, linear positions
  *sequence = core::ResampleSequence(*sequence, skeleton.num_joints(), t_out, options);
  sequence->fps = fps;  // exact, not the scaled value's rounding
  if (has_rotations)
    for (core::ActorMotion& a : sequence->actors) ComputeJoints(skeleton, sequence->num_frames, &a);
}

std::vector<float> AxisAngleToSixd(const std::vector<double>& poses, int num_frames, int row,
                                   const std::vector<int>& map, const double* root_turn,
                                   const std::string& source, const std::string& field) {
  const size_t J = map.size();
  std::vector<float> out(static_cast<size_t>(num_frames) * J * 6);
  for (int t = 0; t < num_frames; ++t) {
    for (size_t j = 0; j < J; ++j) {
      const double* aa = &poses[static_cast<size_t>(t) * row + 3 * static_cast<size_t>(map[j])];
      if (!std::isfinite(aa[0]) || !std::isfinite(aa[1]) || !std::isfinite(aa[2]))
        throw InputError(source, field,
                         "frame " + std::to_string(t) + " joint " + std::to_string(map[j]) +
                             ": a non-finite axis-angle value");
      double R[9], d[6];
      core::AngleAxisToRotationMatrix(aa, R);
      if (j == 0 && root_turn != nullptr) {
        double turned[9];
        core::MultiplyRotations(root_turn, R, turned);
        std::copy(turned, turned + 9, R);
      }
      core::RotationMatrixToSixd(R, d);
      for (int k = 0; k < 6; ++k) out[(static_cast<size_t>(t) * J + j) * 6 + k] = static_cast<float>(d[k]);
    }
  }
  return out;
}

void ComputeJoints(const core::Skeleton& skeleton, int num_frames, core::ActorMotion* actor) {
  const int J = skeleton.num_joints();
  actor->joints.assign(static_cast<size_t>(num_frames) * J * 3, 0.0f);
  core::ForwardKinematicsSixd(skeleton.parents, num_frames, actor->rotations_6d.data(),
                              actor->rest_offsets.data(), actor->root.data(),
                              actor->joints.data());
}

std::vector<float> RestOffsetsOfPositions(const core::Skeleton& skeleton, int num_frames,
                                          const std::vector<float>& joints) {
  const int J = skeleton.num_joints();
  std::vector<float> offsets(static_cast<size_t>(J) * 3, 0.0f);
  std::vector<double> lengths;
  for (int j = 0; j < J; ++j) {
    const int p = skeleton.parents[j];
    if (p < 0) continue;
    double mean[3] = {0, 0, 0};
    lengths.clear();
    for (int t = 0; t < num_frames; ++t) {
      const float* x = &joints[(static_cast<size_t>(t) * J) * 3];
      double d[3], n = 0;
      for (int c = 0; c < 3; ++c) {
        d[c] = x[3 * j + c] - x[3 * p + c];
        n += d[c] * d[c];
      }
      n = std::sqrt(n);
      lengths.push_back(n);
      if (n > 0)
        for (int c = 0; c < 3; ++c) mean[c] += d[c] / n;
    }
    if (lengths.empty()) continue;
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    const double median = lengths[lengths.size() / 2];
    const double norm = std::sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]);
    if (norm <= 0) continue;
    for (int c = 0; c < 3; ++c)
      offsets[3 * j + c] = static_cast<float>(median * mean[c] / norm);
  }
  return offsets;
}

std::string VoteUpAxis(const core::Skeleton& skeleton, size_t count,
                       const std::function<bool(size_t, core::Sequence*)>& fill,
                       const std::string& source, const std::string& field) {
  std::map<std::string, int> votes;
  for (size_t i = 0; i < count; ++i) {
    core::Sequence s;
    if (!fill(i, &s)) continue;
    const core::UpAxisGuess g = core::DetectUpAxis(skeleton, s);
    if (!g.axis.empty()) ++votes[g.axis];
  }
  std::string best;
  int most = 0;
  for (const auto& [axis, n] : votes)
    if (n > most) best = axis, most = n;
  if (best.empty())
    throw InputError(source, field,
                     "cannot tell the up axis (no sequence has the head clearly above the feet); "
                     "give --up y|-y|z|-z");
  return best;
}

void ListInputs(const std::string& in, const std::string& suffix, std::string* root,
                std::vector<std::string>* files) {
  std::error_code ec;
  if (fs::is_regular_file(in, ec)) {
    *root = fs::path(in).parent_path().string();
    *files = {fs::path(in).filename().string()};
  } else {
    *root = in;
    *files = ListFilesWithSuffix(in, suffix);
  }
}

namespace {

// Entries of `folder` in name order, so that which of two links to one
// folder is read does not depend on the file system's order.
void ListSorted(const fs::path& folder, const fs::path& relative, const std::string& suffix, int depth,
                std::set<std::string>* visited, std::vector<std::string>* files) {
  std::error_code ec;
  std::vector<fs::directory_entry> entries;
  for (fs::directory_iterator it(folder, fs::directory_options::skip_permission_denied, ec), end;
       !ec && it != end; it.increment(ec))
    entries.push_back(*it);
  if (ec) throw InputError(folder.string(), "", "cannot list the folder: " + ec.message());
  std::sort(entries.begin(), entries.end(),
            [](const fs::directory_entry& a, const fs::directory_entry& b) { return a.path() < b.path(); });
  for (const fs::directory_entry& e : entries) {
    const std::string name = e.path().filename().string();
    if (e.is_directory(ec)) {
      // A folder reached twice (a link loop, or two links to one folder) is
      // read once; linked folders are followed to a bounded depth.
      const fs::path canonical = fs::canonical(e.path(), ec);
      if (!ec && depth < 32 && visited->insert(canonical.string()).second)
        ListSorted(e.path(), relative / name, suffix, depth + 1, visited, files);
      continue;
    }
    if (name.size() < suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    if (e.is_regular_file(ec)) files->push_back((relative / name).generic_string());
  }
}

}  // namespace

std::vector<std::string> ListFilesWithSuffix(const std::string& root, const std::string& suffix) {
  std::error_code ec;
  if (!fs::is_directory(root, ec))
    throw UsageError("import: --in '" + root + "' is not a folder");
  std::set<std::string> visited = {fs::canonical(root, ec).string()};
  std::vector<std::string> files;
  ListSorted(root, fs::path(), suffix, 0, &visited, &files);
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw UsageError("import: no " + suffix + " file under '" + root + "' (searched recursively)");
  return files;
}

namespace {

// Resamples and refines an item's sequences, moves the ones refinement
// rejects to its rejects, and writes the rest to `file` (in order).
void RefineItem(const ImportSource& source, const ImportOptions& options, const std::string& file,
                ImportedItem* item) {
  std::vector<core::Sequence> kept;
  for (core::Sequence& s : item->sequences) {
    ResampleImported(source.skeleton(), source.has_rotations(), options.fps, &s);
    refine::RefineOptions r = options.refine_options;
    r.threads = 1;  // items run in parallel
    const refine::SequenceSummary summary = refine::RefineSequence(source.skeleton(), &s, r);
    if (summary.rejected) {
      item->rejects.push_back({s.name, "refine_failed", summary.reject_detail});
      continue;
    }
    kept.push_back(std::move(s));
  }
  item->sequences = std::move(kept);
  if (item->sequences.empty()) return;
  core::Dataset d;
  d.skeleton = source.skeleton();
  for (const ActionClass& c : source.classes()) {
    d.class_names.push_back(c.name);
    d.class_source_ids.push_back(c.source_id);
  }
  d.sequences = item->sequences;
  d.provenance.source = options.source;
  formats::WriteDataset(file, d);
}

}  // namespace

ImportReport RunImport(const ImportOptions& options_in, const std::string& out,
                       core::Provenance provenance, core::ProgressBar* progress) {
  const auto start = std::chrono::steady_clock::now();
  ImportOptions options = options_in;
  const std::string problem = options.Check();
  if (!problem.empty()) throw UsageError("import options: " + problem);
  std::unique_ptr<ImportSource> source = options.source == "ntu-kinect" ? MakeNtuKinectSource(options)
                                         : options.source == "amass"    ? MakeAmassSource(options)
                                         : options.source == "h36m"     ? MakeH36mSource(options)
                                         : options.source == "uestc"    ? MakeUestcSource(options)
                                                                        : MakeHumanAct12Source(options);
  const int64_t n = source->num_items();
  if (progress) progress->SetTotal(n);

  // Pass 1: every item, in parallel, keeping metadata and rejects only
  // (with refine, the refined sequences go to the journal).
  std::optional<ImportJournal> journal;
  if (options.refine) journal.emplace(out);
  std::vector<std::vector<core::Sequence>> metadata(static_cast<size_t>(n));
  std::vector<std::vector<core::Reject>> rejects(static_cast<size_t>(n));
  tbb::parallel_for(int64_t{0}, n, [&](int64_t i) {
    ImportedItem item = ReadGuarded(*source, i);
    if (journal) RefineItem(*source, options, journal->File(i), &item);
    for (core::Sequence& s : item.sequences) {
      s.num_frames = ResampledFrames(s.num_frames, s.fps, options.fps);
      if (NeedsResampling(s.fps, options.fps)) s.fps = options.fps;
      // Only the metadata stays: release the frames (clear() and `= {}`
      // keep the capacity, and memory would grow with the corpus).
      for (core::ActorMotion& a : s.actors) {
        std::vector<float>().swap(a.rotations_6d);
        std::vector<float>().swap(a.root);
        std::vector<float>().swap(a.joints);
        std::vector<uint8_t>().swap(a.valid);
      }
    }
    metadata[static_cast<size_t>(i)] = std::move(item.sequences);
    rejects[static_cast<size_t>(i)] = std::move(item.rejects);
    if (progress) {
      progress->Increment();
      if (!rejects[static_cast<size_t>(i)].empty())
        progress->IncrementExtra(static_cast<int64_t>(rejects[static_cast<size_t>(i)].size()));
    }
  });

  core::Dataset meta;
  meta.skeleton = source->skeleton();
  std::vector<Origin> origins;
  std::set<std::string> names;
  for (int64_t i = 0; i < n; ++i) {
    auto& item = metadata[static_cast<size_t>(i)];
    for (size_t k = 0; k < item.size(); ++k) {
      core::Sequence& s = item[k];
      if (s.num_frames < options.min_frames) {
        meta.rejects.push_back({s.name, "too_short",
                                std::to_string(s.num_frames) + " frames (at least " +
                                    std::to_string(options.min_frames) + " wanted)"});
        continue;
      }
      if (!names.insert(s.name).second) {
        meta.rejects.push_back({s.name, "duplicate_name",
                                "another input gives a sequence of this name (from " +
                                    source->item_name(i) + ")"});
        continue;
      }
      origins.push_back({i, k});
      meta.sequences.push_back(std::move(s));
    }
    for (core::Reject& r : rejects[static_cast<size_t>(i)]) meta.rejects.push_back(std::move(r));
  }
  metadata.clear();
  for (core::Reject& r : source->listing_rejects()) meta.rejects.push_back(std::move(r));

  // The class table: all of the source's, or the ones present (table order).
  const std::vector<ActionClass>& table = source->classes();
  std::vector<int> new_label(table.size(), -1);
  std::vector<bool> present(table.size(), false);
  for (const core::Sequence& s : meta.sequences) {
    if (s.label < 0 || static_cast<size_t>(s.label) >= table.size())
      throw std::logic_error("import: a source gave label " + std::to_string(s.label));
    present[static_cast<size_t>(s.label)] = true;
  }
  for (size_t c = 0; c < table.size(); ++c) {
    if (!source->keep_all_classes() && !present[c]) continue;
    new_label[c] = static_cast<int>(meta.class_names.size());
    meta.class_names.push_back(table[c].name);
    meta.class_source_ids.push_back(table[c].source_id);
  }
  for (core::Sequence& s : meta.sequences) s.label = new_label[static_cast<size_t>(s.label)];

  // Name order, as every dsag writer.
  std::vector<size_t> order(meta.sequences.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return meta.sequences[a].name < meta.sequences[b].name;
  });
  {
    std::vector<core::Sequence> sorted;
    std::vector<Origin> sorted_origins;
    for (size_t k : order) {
      sorted.push_back(std::move(meta.sequences[k]));
      sorted_origins.push_back(origins[k]);
    }
    meta.sequences = std::move(sorted);
    origins = std::move(sorted_origins);
  }
  std::stable_sort(meta.rejects.begin(), meta.rejects.end(),
                   [](const core::Reject& a, const core::Reject& b) { return a.name < b.name; });

  ImportReport report;
  report.inputs = n;
  report.sequences = static_cast<int64_t>(meta.sequences.size());
  report.frames = meta.TotalFrames();
  report.rejects = static_cast<int64_t>(meta.rejects.size());
  for (const core::Reject& r : meta.rejects) {
    ++report.rejects_by_reason[r.reason];
    report.internal_errors += r.reason == "internal_error";
  }
  report.classes = static_cast<int64_t>(meta.class_names.size());
  report.skeleton = meta.skeleton.Id();
  report.rest = source->rest_description();
  report.up = source->up_axis();
  provenance.source = options.source;
  meta.provenance = provenance;

  // Pass 2: the frames, a block of sequences at a time, its items read in parallel.
  const int64_t block = 64;
  std::vector<core::Sequence> current;
  int64_t current_start = -1;
  formats::WriteDatasetStreaming(
      out, meta, source->has_rotations(), [&](int64_t k) -> const core::Sequence& {
        if (current_start < 0 || k < current_start ||
            k >= current_start + static_cast<int64_t>(current.size())) {
          current_start = k;
          const int64_t count = std::min<int64_t>(block, static_cast<int64_t>(origins.size()) - k);
          current.assign(static_cast<size_t>(count), core::Sequence());
          // Each item of the block is read once, however many of its
          // sequences (BABEL clips of one file) the block holds.
          std::map<int64_t, std::vector<int64_t>> slots;  // item -> positions in the block
          for (int64_t b = 0; b < count; ++b) slots[origins[static_cast<size_t>(k + b)].item].push_back(b);
          const std::vector<std::pair<int64_t, std::vector<int64_t>>> items(slots.begin(), slots.end());
          tbb::parallel_for(size_t{0}, items.size(), [&](size_t u) {
            const int64_t item_index = items[u].first;
            std::optional<formats::DatasetReader> refined;
            ImportedItem item;
            if (journal) {
              refined.emplace(journal->File(item_index));  // refined in pass 1
            } else {
              item = source->Read(item_index);  // it read once already: it reads again
            }
            for (const int64_t b : items[u].second) {
              const Origin& o = origins[static_cast<size_t>(k + b)];
              core::Sequence s;
              if (refined) {
                s = refined->ReadSequence(static_cast<int64_t>(o.index));
              } else {
                if (o.index >= item.sequences.size())
                  throw std::logic_error("import: " + source->item_name(o.item) +
                                         " gave fewer sequences on its second reading");
                s = std::move(item.sequences[o.index]);
                ResampleImported(source->skeleton(), source->has_rotations(), options.fps, &s);
              }
              s.label = meta.sequences[static_cast<size_t>(k + b)].label;
              current[static_cast<size_t>(b)] = std::move(s);
            }
          });
        }
        const core::Sequence& s = current[static_cast<size_t>(k - current_start)];
        if (s.name != meta.sequences[static_cast<size_t>(k)].name ||
            s.num_frames != meta.sequences[static_cast<size_t>(k)].num_frames)
          throw std::logic_error("import: " + s.name + " differs on its second reading");
        return s;
      });
  report.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace dsag::prep
