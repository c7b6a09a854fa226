#include "prep/pipeline.h"

#include <spdlog/spdlog.h>

#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/text.h"
#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "core/skeleton.h"
#include "core/version.h"
#include "formats/dataset.h"
#include "formats/npy.h"
#include "prep/expose_reader.h"
#include "prep/vibe_reader.h"
#include "prep/pipeline_stages.h"
#include "refine/refiner.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using core::UsageError;
using internal::Fixed;
using internal::MakeReject;

constexpr char kJournalConfig[] = "journal.yaml";

bool OneOf(const std::string& v, std::initializer_list<const char*> options) {
  for (const char* o : options)
    if (v == o) return true;
  return false;
}

std::string SafeFileName(const std::string& name) {
  std::string out;
  for (const char c : name)
    out +=
        (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  return out;
}

// The whole-file dataset skeleton shared by journal entries and the output.
core::Dataset EmptyDataset(const PrepOptions& options, const core::Skeleton& skeleton,
                           const core::Provenance& provenance) {
  core::Dataset d;
  d.skeleton = skeleton;
  for (const ActionClass* c : options.classes.Labelled()) {
    d.class_names.push_back(c->name);
    d.class_source_ids.push_back(c->source_id);
  }
  d.provenance = provenance;
  return d;
}

void BindTrackerOptions(TrackerOptions* o, formats::ConfigBinder* b, const std::string& prefix) {
  auto key = [&](const char* k) { return prefix + "." + k; };
  b->Bind(key("max_center_distance"), &o->max_center_distance, "box heights, one frame unseen");
  b->Bind(key("center_distance_growth"), &o->center_distance_growth, "per further frame unseen");
  b->Bind(key("max_size_ratio"), &o->max_size_ratio, "box heights differ at most by this factor");
  b->Bind(key("max_root_distance_m"), &o->max_root_distance_m, "3D root gate, one frame unseen");
  b->Bind(key("root_distance_growth_m"), &o->root_distance_growth_m, "per further frame unseen");
  b->Bind(key("center_weight"), &o->center_weight, "cost per box height of centre distance");
  b->Bind(key("root_weight"), &o->root_weight, "cost per metre of root distance");
  b->Bind(key("constant_velocity"), &o->constant_velocity, "predict with a fitted velocity");
  b->Bind(key("velocity_window"), &o->velocity_window, "detections the velocity is fitted to");
  b->Bind(key("max_prediction_frames"), &o->max_prediction_frames, "extrapolation limit");
  b->Bind(key("max_gap_frames"), &o->max_gap_frames, "a track unseen longer ends");
  b->Bind(key("stitch"), &o->stitch, "join track fragments across longer gaps");
  b->Bind(key("stitch_max_gap_frames"), &o->stitch_max_gap_frames, "longest gap stitched");
  b->Bind(key("stitch_window"), &o->stitch_window, "detections averaged at each end");
  b->Bind(key("stitch_max_root_distance_m"), &o->stitch_max_root_distance_m, "metres");
  b->Bind(key("stitch_root_distance_growth_m"), &o->stitch_root_distance_growth_m,
          "metres per frame of gap");
  b->Bind(key("min_track_frames"), &o->min_track_frames, "shorter tracks are spurious");
}

void BindOutlierOptions(OutlierOptions* o, formats::ConfigBinder* b, const std::string& prefix) {
  auto key = [&](const char* k) { return prefix + "." + k; };
  b->Bind(key("window"), &o->window, "neighbours compared on each side");
  b->Bind(key("rotation_threshold_deg"), &o->rotation_threshold_deg,
          "a body joint deviating more is off");
  b->Bind(key("min_joints"), &o->min_joints, "joints off for an outlier frame");
  b->Bind(key("root_threshold_m"), &o->root_threshold_m, "or the root off by more");
}

}  // namespace

std::string FilterOptions::Check() const {
  if (min_frames < 1) return "filters.min_frames must be >= 1";
  if (max_gap_frames < 0) return "filters.max_gap_frames must be >= 0";
  if (max_frames < min_frames) return "filters.max_frames must be >= filters.min_frames";
  if (!(max_bone_length_m > 0)) return "filters.max_bone_length_m must be positive";
  if (!(max_outlier_fraction >= 0 && max_outlier_fraction <= 1))
    return "filters.max_outlier_fraction must be in [0, 1]";
  if (!OneOf(front_facing_mode, {"off", "release", "geometric", "both"}))
    return "filters.front_facing.mode must be off, release, geometric or both, got '" +
           front_facing_mode + "'";
  if (release_views.size() % 2 != 0)
    return "filters.front_facing.release_views must be (camera, replication) pairs";
  if (!(max_facing_angle_deg > 0 && max_facing_angle_deg <= 180))
    return "filters.front_facing.max_angle_deg must be in (0, 180]";
  if (!(contact_min_distance_m >= 0)) return "filters.contact.min_distance_m must be >= 0";
  if (!(contact_quantile >= 0 && contact_quantile <= 1))
    return "filters.contact.quantile must be in [0, 1]";
  return outliers.Check();
}

void PrepOptions::Bind(formats::ConfigBinder* b) {
  b->Bind("source", &source, "expose | vibe");
  b->Bind("fps", &fps, "frame rate of the videos");
  b->Bind("camera.focal_px", &camera.focal_px, "real camera focal length, pixels");
  b->Bind("camera.image_width", &camera.image_width, "pixels");
  b->Bind("camera.image_height", &camera.image_height, "pixels");
  b->Bind("expose.first_frame_number", &first_frame_number, "number of the first image");
  b->Bind("splits", &splits, "cross_subject | cross_setup");
  b->Bind("rest_offsets", &rest_offsets, "auto | posed_joints | template | body_model");
  BindTrackerOptions(&tracking, b, "tracking");
  b->Bind("filters.min_frames", &filters.min_frames, "shorter sequences are rejected");
  b->Bind("filters.max_frames", &filters.max_frames, "longer sequences are rejected");
  b->Bind("filters.max_gap_frames", &filters.max_gap_frames, "longest missing run of an actor");
  b->Bind("filters.max_bone_length_m", &filters.max_bone_length_m,
          "longer rest bones are a broken estimate");
  b->Bind("filters.max_outlier_fraction", &filters.max_outlier_fraction,
          "of an actor's observed frames");
  BindOutlierOptions(&filters.outliers, b, "filters.outliers");
  b->Bind("filters.front_facing.mode", &filters.front_facing_mode,
          "off | release | geometric | both");
  b->Bind("filters.front_facing.release_views", &filters.release_views,
          "(camera, replication) pairs kept by the release rule");
  b->Bind("filters.front_facing.max_angle_deg", &filters.max_facing_angle_deg,
          "geometric rule: median facing angle at most this");
  b->Bind("filters.contact.enabled", &filters.contact_enabled, "reject measured body contact");
  b->Bind("filters.contact.min_distance_m", &filters.contact_min_distance_m,
          "closer than this is contact");
  b->Bind("filters.contact.quantile", &filters.contact_quantile,
          "low quantile over frames of the closest joint pair");
  b->Bind("refine.enabled", &refine, "refine every sequence (refine/)");
  b->SetPrefix("refine");
  refine_options.Bind(b);
  b->SetPrefix("");
  b->Bind("classes_select", &classes.select, "keep | all");
  b->Bind("classes", &class_rows, "id, name, actors, contact, keep, note");
}

void PrepOptions::Finalize(const std::string& source_name) {
  classes.Load(class_rows, source_name);
}

std::string PrepOptions::Check() const {
  if (!OneOf(source, {"expose", "vibe"}))
    return "source must be expose or vibe, got '" + source + "'";
  if (!(fps > 0) || !std::isfinite(fps)) return "fps must be positive";
  if (std::string e = camera.Check(); !e.empty()) return e;
  for (const std::string& s : splits)
    if (!OneOf(s, {"cross_subject", "cross_setup"}))
      return "splits: unknown split '" + s + "' (cross_subject | cross_setup)";
  if (!OneOf(rest_offsets, {"auto", "posed_joints", "template", "body_model"}))
    return "rest_offsets must be auto, posed_joints, template or body_model, got '" + rest_offsets +
           "'";
  if (rest_offsets == "posed_joints" && source == "vibe")
    return "rest_offsets = posed_joints needs smplh52 joints, which VIBE does not report "
           "(use auto, template or body_model)";
  if (rest_offsets == "body_model" && body_model.empty())
    return "rest_offsets = body_model needs --body-model FILE.npz";
  if (std::string e = tracking.Check(); !e.empty()) return "tracking: " + e;
  if (std::string e = filters.Check(); !e.empty()) return e;
  if (std::string e = refine_options.Check(); !e.empty()) return "refine: " + e;
  if (classes.classes.empty()) return "classes: the class table is empty (give --config)";
  return classes.Check();
}

std::string UseManifest(const std::string& manifest_option, PrepInput* input,
                        PrepOptions* options) {
  input->manifest.clear();
  if (manifest_option.empty()) {
    input->manifest = FindCorpusManifest(input->root);
    if (!input->manifest.empty())
      spdlog::info("reading {} (the corpus's manifest: its class table, names and ids)",
                   input->manifest);
  } else if (manifest_option != "none") {
    input->manifest = manifest_option;
  }
  if (!input->manifest.empty())
    if (auto table = ManifestClassTable(ReadManifest(input->manifest), options->classes,
                                        input->manifest))
      options->classes = std::move(*table);
  return input->manifest;
}

std::vector<VideoJob> ListVideos(const PrepInput& input, const PrepOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(input.root, ec))
    throw UsageError("prep: --in " + input.root + " is not a folder");
  if (input.shard_count < 1 || input.shard_index < 1 || input.shard_index > input.shard_count)
    throw UsageError("prep: --shard K/N needs 1 <= K <= N");
  std::set<std::string> folders;
  // Links that cannot be followed (a loop, a missing target): each becomes a
  // reject row of its own; the run goes on.
  std::map<std::string, std::string> broken_links;
  for (const auto& entry : fs::directory_iterator(input.root, ec)) {
    std::error_code looked, link;
    if (!entry.is_directory(looked)) {
      // A link whose target cannot be reached; other non-folders are no video.
      std::error_code target;
      if (entry.is_symlink(link) && (looked || !fs::exists(entry.path(), target)))
        broken_links[entry.path().filename().string()] =
            looked ? looked.message() : std::string("its target does not exist");
      continue;
    }
    // A prep journal (an output written inside the input) is no video.
    std::error_code e2;
    if (fs::exists(entry.path() / kJournalConfig, e2)) continue;
    folders.insert(entry.path().filename().string());
  }
  if (ec) throw InputError(input.root, "", "cannot list the folder: " + ec.message());

  std::vector<VideoJob> jobs;
  auto set_class = [&](VideoJob* job, int source_id, const std::string& class_name) {
    int label = -2;
    if (source_id >= 0) {
      job->source_id = source_id;
      label = options.classes.LabelOf(source_id);
    } else {
      label = options.classes.LabelOfName(class_name);
      for (const auto& c : options.classes.classes)
        if (c.name == class_name) job->source_id = c.source_id;
    }
    const std::string what =
        source_id >= 0 ? "class id " + std::to_string(source_id) : "class '" + class_name + "'";
    if (label == -2) {
      job->rejects.push_back(MakeReject(job->name, "unknown_class",
                                        what + " is not in the class table of the config"));
    } else if (label == -1) {
      job->rejects.push_back(
          MakeReject(job->name, "class_not_kept", what + " is not kept by the config"));
    } else {
      job->label = label;
      job->actors = options.classes.Find(job->source_id)->actors;
    }
  };

  for (const auto& [link, why] : broken_links) {
    VideoJob job;
    job.folder = (fs::path(input.root) / link).string();
    job.key = link;
    job.name = link;
    job.rejects.push_back(
        MakeReject(link, "bad_input", "the link " + job.folder + " cannot be followed: " + why));
    jobs.push_back(std::move(job));
  }
  if (input.manifest.empty()) {
    for (const std::string& folder : folders) {
      VideoJob job;
      job.folder = (fs::path(input.root) / folder).string();
      job.key = folder;
      job.name = folder;
      const auto ntu = ParseNtuName(folder);
      if (!ntu) {
        job.rejects.push_back(MakeReject(folder, "bad_name",
                                         "folder name is not an NTU name SsssCcccPpppRrrrAaaa "
                                         "(give --manifest for other datasets)"));
      } else {
        job.name = folder.substr(0, 20);
        job.setup = ntu->setup, job.camera = ntu->camera, job.performer = ntu->performer,
        job.replication = ntu->replication;
        job.splits = NtuSplits(job.setup, job.performer, options.splits);
        set_class(&job, ntu->action, "");
      }
      jobs.push_back(std::move(job));
    }
  } else {
    const std::vector<ManifestEntry> entries = ReadManifest(input.manifest);
    std::set<std::string> listed;
    for (const ManifestEntry& e : entries) {
      listed.insert(e.folder);
      VideoJob job;
      job.folder = (fs::path(input.root) / e.folder).string();
      job.key = e.folder;
      job.name = e.name;
      job.setup = e.setup, job.camera = e.camera, job.performer = e.performer,
      job.replication = e.replication;
      job.splits = NtuSplits(job.setup, job.performer, options.splits);
      for (const auto& [split, value] : e.splits) job.splits[split] = value;
      if (!folders.count(e.folder))
        job.rejects.push_back(MakeReject(e.name, "missing_video",
                                         "manifest line " + std::to_string(e.line) +
                                             " names folder '" + e.folder + "', not found in " +
                                             input.root));
      else
        set_class(&job, e.source_id, e.class_name);
      jobs.push_back(std::move(job));
    }
    for (const std::string& folder : folders)
      if (!listed.count(folder)) {
        VideoJob job;
        job.folder = (fs::path(input.root) / folder).string();
        job.key = folder;
        job.name = folder;
        job.rejects.push_back(
            MakeReject(folder, "not_in_manifest", "folder is not listed in " + input.manifest));
        jobs.push_back(std::move(job));
      }
  }
  // Folder names are any bytes; names in the file are UTF-8, with each
  // undecodable byte written as the text \xNN (the folder itself is still
  // read by its real name, job.folder; the journal keys by job.key).
  for (VideoJob& job : jobs) job.name = core::EscapeInvalidUtf8(job.name);
  std::stable_sort(jobs.begin(), jobs.end(),
                   [](const VideoJob& a, const VideoJob& b) { return a.name < b.name; });
  // Of several folders giving one sequence name, the first (in folder order)
  // that would be read is kept.
  for (size_t first = 0; first < jobs.size();) {
    size_t end = first;
    while (end < jobs.size() && jobs[end].name == jobs[first].name) ++end;
    const VideoJob* kept = nullptr;
    for (size_t i = first; i < end; ++i) {
      if (!jobs[i].rejects.empty()) continue;
      if (kept == nullptr) {
        kept = &jobs[i];
        continue;
      }
      jobs[i].rejects.push_back(MakeReject(
          jobs[i].name, "duplicate_name",
          "folder " + jobs[i].folder + " gives the same sequence name as " + kept->folder));
    }
    first = end;
  }
  return jobs;
}

std::vector<VideoJob> ShardJobs(std::vector<VideoJob> jobs, int index, int count) {
  std::vector<VideoJob> shard;
  for (size_t i = 0; i < jobs.size(); ++i)
    if (static_cast<int>(i % count) == index - 1) shard.push_back(std::move(jobs[i]));
  return shard;
}

std::optional<std::pair<int, int>> ParseShard(const std::string& text) {
  int k = 0, n = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d/%d%c", &k, &n, &tail) == 2 && n >= 1 && k >= 1 && k <= n)
    return std::make_pair(k, n);
  return std::nullopt;
}


namespace {

// The journal of a run: one dataset file per finished video.
class Journal {
 public:
  Journal(std::string dir, std::string identity) : dir_(std::move(dir)), id_(std::move(identity)) {}

  // Creates (or, with resume, checks) the folder.
  void Open(bool resume) {
    std::error_code ec;
    const std::string marker = (fs::path(dir_) / kJournalConfig).string();
    if (resume && fs::exists(marker, ec)) {
      std::ifstream in(marker);
      std::stringstream text;
      text << in.rdbuf();
      if (text.str() != id_)
        throw UsageError("prep --resume: the journal " + dir_ +
                         " was made with another configuration or input; run without --resume "
                         "to start over");
      return;
    }
    fs::remove_all(dir_, ec);
    fs::create_directories(dir_, ec);
    if (ec) throw InputError(dir_, "", "cannot create the journal folder: " + ec.message());
    formats::WriteFileAtomic(marker, reinterpret_cast<const uint8_t*>(id_.data()), id_.size());
  }

  // One file per video folder: its name made safe, plus a hash of the exact
  // name, so folders that differ only in unsafe characters stay apart.
  std::string EntryPath(const VideoJob& job) const {
    uint64_t h = 1469598103934665603ull;  // FNV-1a.
    for (const unsigned char c : job.key) h = (h ^ c) * 1099511628211ull;
    char hash[17];
    std::snprintf(hash, sizeof(hash), "%016llx", static_cast<unsigned long long>(h));
    return (fs::path(dir_) / (SafeFileName(job.key) + "-" + hash + ".h5")).string();
  }
  bool Has(const VideoJob& job) const {
    std::error_code ec;
    return fs::exists(EntryPath(job), ec);
  }
  void Remove() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_, id_;
};

}  // namespace

PrepReport RunPrep(const PrepInput& input, const PrepOptions& options, const std::string& out,
                   bool resume, const core::Provenance& provenance, core::ProgressBar* progress) {
  const auto start = std::chrono::steady_clock::now();
  if (const std::string e = options.Check(); !e.empty()) throw UsageError("prep options: " + e);
  const core::Skeleton skeleton = core::SkeletonFromId("smplh52");
  std::optional<BodyModel> body_model;
  if (!options.body_model.empty()) body_model = LoadBodyModel(options.body_model);

  std::vector<VideoJob> all = ListVideos(input, options);
  PrepReport report;
  report.all_videos = static_cast<int64_t>(all.size());
  const std::vector<VideoJob> jobs =
      ShardJobs(std::move(all), input.shard_index, input.shard_count);
  report.videos = static_cast<int64_t>(jobs.size());
  if (progress) progress->SetTotal(report.videos);
  // What makes results comparable: the effective config (the caller's
  // provenance carries it), the body model, the input, the shard and the
  // program that computes them.
  const std::string identity =
      "config: |\n" + provenance.config_yaml + "\nbody_model: " + options.body_model +
      "\ninput: " + fs::absolute(input.root).string() + "\nmanifest: " + input.manifest +
      "\nshard: " + std::to_string(input.shard_index) + "/" + std::to_string(input.shard_count) +
      "\ndsag: " + core::Version() + " " + core::GitSha() + "\n";
  Journal journal(out + ".journal", identity);
  journal.Open(resume);
  // A write killed before its rename leaves <out>.tmp-*; nothing else uses them.
  {
    const fs::path target = fs::absolute(out);
    const std::string prefix = target.filename().string() + ".tmp-";
    std::error_code ec;
    std::vector<fs::path> stale;
    for (const auto& e : fs::directory_iterator(target.parent_path(), ec))
      if (e.path().filename().string().rfind(prefix, 0) == 0) stale.push_back(e.path());
    for (const fs::path& f : stale) fs::remove(f, ec);
  }

  core::Provenance entry_provenance;
  entry_provenance.source = options.source;
  std::vector<size_t> pending;
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (resume && journal.Has(jobs[i])) {
      ++report.resumed;
      if (progress) {
        progress->Increment();
        progress->IncrementExtra(static_cast<int64_t>(
            formats::DatasetReader(journal.EntryPath(jobs[i])).rejects().size()));
      }
    } else {
      pending.push_back(i);
    }
  }
  if (input.stop_after >= 0 && static_cast<int64_t>(pending.size()) > input.stop_after) {
    pending.resize(static_cast<size_t>(input.stop_after));
    report.stopped = true;
  }
  std::exception_ptr fatal;
  std::mutex fatal_mutex;
  std::atomic<bool> stop{false};
  tbb::parallel_for(size_t{0}, pending.size(), [&](size_t k) {
    if (stop.load()) return;
    const VideoJob& job = jobs[pending[k]];
    try {
      VideoResult r = ProcessVideo(job, options, skeleton, body_model ? &*body_model : nullptr);
      core::Dataset entry = EmptyDataset(options, skeleton, entry_provenance);
      entry.sequences = std::move(r.sequences);
      entry.rejects = std::move(r.rejects);
      try {
        formats::WriteDataset(journal.EntryPath(job), entry);
      } catch (const UsageError&) {
        throw;
      } catch (const core::EnvironmentError&) {
        // A full disk: the video is not done (no journal entry), so --resume
        // redoes it once space is freed; the whole run stops here.
        throw;
      } catch (const std::exception& e) {
        // The result could not be stored: the video becomes one reject.
        entry.sequences.clear();
        entry.rejects.push_back(
            MakeReject(job.name, "internal_error",
                       std::string("its result could not be written: ") + e.what()));
        formats::WriteDataset(journal.EntryPath(job), entry);
      }
      if (progress) progress->IncrementExtra(static_cast<int64_t>(entry.rejects.size()));
    } catch (...) {
      // A usage error, an environment failure, or a journal that cannot be
      // written at all: stop.
      std::lock_guard<std::mutex> lock(fatal_mutex);
      if (!fatal) fatal = std::current_exception();
      stop = true;
    }
    if (progress) progress->Increment();
  });
  if (fatal) std::rethrow_exception(fatal);
  if (report.stopped) {
    report.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
  }

  // Assemble: metadata of every entry in name order, then stream the frames.
  core::Dataset meta = EmptyDataset(options, skeleton, provenance);
  std::vector<std::pair<size_t, int64_t>> where;  // (job, index in its entry)
  std::vector<std::string> entry_paths(jobs.size());
  bool rotations = false;
  for (size_t i = 0; i < jobs.size(); ++i) {
    entry_paths[i] = journal.EntryPath(jobs[i]);
    const formats::DatasetReader reader(entry_paths[i]);
    for (const core::Reject& r : reader.rejects()) {
      meta.rejects.push_back(r);
      ++report.rejects_by_reason[r.reason];
      report.internal_errors += r.reason == "internal_error";
    }
    for (int64_t s = 0; s < reader.num_sequences(); ++s) {
      meta.sequences.push_back(reader.metadata()[s]);
      where.emplace_back(i, s);
      report.frames += reader.metadata()[s].num_frames;
      const auto det = reader.metadata()[s].columns.find("filter_detections");
      if (det != reader.metadata()[s].columns.end())
        report.detections += static_cast<int64_t>(det->second);
    }
    rotations |= reader.has_rotations();
  }
  std::stable_sort(meta.rejects.begin(), meta.rejects.end(),
                   [](const core::Reject& a, const core::Reject& b) { return a.name < b.name; });
  report.sequences = static_cast<int64_t>(meta.sequences.size());
  report.rejects = static_cast<int64_t>(meta.rejects.size());
  core::Sequence current;
  formats::WriteDatasetStreaming(out, meta, rotations, [&](int64_t i) -> const core::Sequence& {
    const auto [job, index] = where[static_cast<size_t>(i)];
    current = formats::DatasetReader(entry_paths[job]).ReadSequence(index);
    return current;
  });
  journal.Remove();
  report.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::optional<std::pair<int, int>> ShardOfCommandLine(const std::string& command_line) {
  std::istringstream words(command_line);
  std::string w, value;
  while (words >> w) {
    if (w == "--shard") {
      if (!(words >> value)) return std::nullopt;
    } else if (w.rfind("--shard=", 0) == 0) {
      value = w.substr(8);
    } else {
      continue;
    }
    return ParseShard(value);
  }
  return std::nullopt;
}

MergeReport MergeDatasets(const std::vector<std::string>& inputs, const std::string& out,
                          core::Provenance provenance, const MergeOptions& options) {
  if (inputs.empty()) throw UsageError("merge: no input");
  std::vector<formats::DatasetReader> readers;
  for (const std::string& path : inputs) readers.emplace_back(path);
  const formats::DatasetReader& first = readers.front();
  for (size_t i = 1; i < readers.size(); ++i) {
    const formats::DatasetReader& r = readers[i];
    auto differ = [&](const std::string& field, const std::string& what) {
      throw InputError(r.path(), field, what + " differs from " + first.path() + "'s");
    };
    if (r.skeleton().Id() != first.skeleton().Id()) differ("/skeleton", "the skeleton");
    if (r.class_names() != first.class_names() || r.class_source_ids() != first.class_source_ids())
      differ("/classes", "the class table");
    if (r.provenance().source != first.provenance().source) differ("source", "the source");
    if (r.provenance().config_yaml != first.provenance().config_yaml)
      differ("config", "the configuration");
    if (r.has_rotations() != first.has_rotations()) differ("/frames/rotations_6d", "rotations");
  }
  // prep shards (their command line says --shard K/N): all N, once each.
  if (!options.allow_partial_shards) {
    std::map<int, std::string> seen;
    int count = 0;
    for (const formats::DatasetReader& r : readers) {
      const auto shard = ShardOfCommandLine(r.provenance().command_line);
      if (!shard) continue;
      if (count != 0 && shard->second != count)
        throw InputError(r.path(), "command_line",
                         "is shard " + std::to_string(shard->first) + "/" +
                             std::to_string(shard->second) + " but other inputs are of " +
                             std::to_string(count) + " shards");
      count = shard->second;
      if (!seen.emplace(shard->first, r.path()).second)
        throw InputError(r.path(), "command_line",
                         "is shard " + std::to_string(shard->first) + "/" + std::to_string(count) +
                             " like " + seen[shard->first]);
    }
    if (count != 0 && static_cast<int>(seen.size()) != count) {
      std::string missing;
      for (int k = 1; k <= count; ++k)
        if (!seen.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
      throw InputError(first.path(), "command_line",
                       "the inputs are prep shards of " + std::to_string(count) + " but shard(s) " +
                           missing +
                           " are missing (--allow-partial merges them "
                           "anyway)");
    }
  }
  core::Dataset meta;
  meta.skeleton = first.skeleton();
  meta.class_names = first.class_names();
  meta.class_source_ids = first.class_source_ids();
  provenance.source = first.provenance().source;
  provenance.config_yaml = first.provenance().config_yaml;
  meta.provenance = provenance;
  std::vector<std::pair<size_t, int64_t>> where;
  // A video (a sequence, or the part of a reject name before '/') belongs to
  // one input only.
  std::map<std::string, size_t> owner;
  auto claim = [&](const std::string& video, size_t input) {
    const auto [it, fresh] = owner.emplace(video, input);
    if (!fresh && it->second != input)
      throw InputError(readers[input].path(), "/sequences, /rejects",
                       "video '" + video + "' is also in " + readers[it->second].path());
  };
  for (size_t i = 0; i < readers.size(); ++i) {
    for (int64_t s = 0; s < readers[i].num_sequences(); ++s) {
      where.emplace_back(i, s);
      claim(readers[i].metadata()[s].name, i);
    }
    for (const core::Reject& r : readers[i].rejects()) {
      meta.rejects.push_back(r);
      claim(r.name.substr(0, r.name.find('/')), i);
    }
  }
  std::stable_sort(where.begin(), where.end(), [&](const auto& a, const auto& b) {
    return readers[a.first].metadata()[a.second].name < readers[b.first].metadata()[b.second].name;
  });
  MergeReport report;
  report.inputs = static_cast<int64_t>(inputs.size());
  for (size_t k = 0; k < where.size(); ++k) {
    const core::Sequence& s = readers[where[k].first].metadata()[where[k].second];
    if (k > 0 && s.name == readers[where[k - 1].first].metadata()[where[k - 1].second].name)
      throw InputError(
          readers[where[k].first].path(), "/sequences/name",
          "sequence '" + s.name + "' is also in " + readers[where[k - 1].first].path());
    meta.sequences.push_back(s);
    report.frames += s.num_frames;
  }
  std::stable_sort(meta.rejects.begin(), meta.rejects.end(),
                   [](const core::Reject& a, const core::Reject& b) { return a.name < b.name; });
  report.sequences = static_cast<int64_t>(meta.sequences.size());
  report.rejects = static_cast<int64_t>(meta.rejects.size());
  core::Sequence current;
  formats::WriteDatasetStreaming(out, meta, first.has_rotations(),
                                 [&](int64_t i) -> const core::Sequence& {
                                   const auto [r, index] = where[static_cast<size_t>(i)];
                                   current = readers[r].ReadSequence(index);
                                   return current;
                                 });
  return report;
}

}  // namespace dsag::prep
