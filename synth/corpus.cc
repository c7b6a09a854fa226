#include "synth/corpus.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "core/error.h"
#include "core/kinematics.h"
#include "core/logging.h"
#include "core/rotation.h"
#include "core/skeleton.h"
#include "formats/dataset.h"
#include "formats/npy.h"
#include "prep/file_output.h"
#include "synth/random.h"

namespace dsag::synth {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

// Random streams (DeriveSeed purposes).
enum Stream : uint64_t {
  kPlanStream = 101,
  kPerformanceStream,
  kPerformerStream,
  kCameraStream,
  kCorruptionStream,
};

double WrapDegrees(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0) a += 360.0;
  return a - 180.0;
}

// A performer's height: the same in every sequence of the corpus.
double PerformerHeight(const SynthCorpusOptions& c, int performer) {
  SynthRng rng(DeriveSeed(c.seed, performer, kPerformerStream));
  return std::clamp(rng.Normal(c.height_mean_m, c.height_sd_m), c.height_mean_m - 3 * c.height_sd_m,
                    c.height_mean_m + 3 * c.height_sd_m);
}

std::string Fmt(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

// Closest distance between any joint of actor 0 and any joint of actor 1.
double MinActorDistance(const core::Sequence& s, int num_joints) {
  if (s.actors.size() < 2) return -1.0;
  double best = 1e30;
  const auto& a = s.actors[0].joints;
  const auto& b = s.actors[1].joints;
  for (int t = 0; t < s.num_frames; ++t) {
    const size_t base = static_cast<size_t>(t) * num_joints * 3;
    for (int i = 0; i < num_joints; ++i)
      for (int j = 0; j < num_joints; ++j) {
        double d2 = 0;
        for (int k = 0; k < 3; ++k) {
          const double d = a[base + 3 * i + k] - b[base + 3 * j + k];
          d2 += d * d;
        }
        best = std::min(best, d2);
      }
  }
  return std::sqrt(best);
}

core::ActorMotion TruthActor(const SynthActorMotion& m, int T) {
  static const core::Skeleton kSkeleton = core::MakeSkeleton(core::Topology::kSmplh52);
  const int J = kSkeleton.num_joints();
  core::ActorMotion a;
  a.rotations_6d.resize(static_cast<size_t>(T) * J * 6);
  std::vector<float> matrices(m.rotations.begin(), m.rotations.end());
  core::RotationMatricesToSixd(matrices.data(), static_cast<int64_t>(T) * J, a.rotations_6d.data());
  a.root.assign(m.root.begin(), m.root.end());
  a.rest_offsets.assign(m.rest_offsets.begin(), m.rest_offsets.end());
  a.joints.resize(static_cast<size_t>(T) * J * 3);
  // Joints from the stored 6D, so the file is consistent with itself.
  core::ForwardKinematicsSixd(kSkeleton.parents, T, a.rotations_6d.data(), a.rest_offsets.data(),
                              a.root.data(), a.joints.data());
  a.valid.assign(T, 1);
  return a;
}

bool DirectoryIsEmpty(const std::string& dir) {
  std::error_code ec;
  return fs::is_empty(dir, ec) && !ec;
}

// With --force: removes what a previous corpus in `dir` wrote (the videos
// its manifest names, truth.h5, manifest.csv); other files are left alone.
void RemovePreviousCorpus(const std::string& dir) {
  const std::string manifest = dir + "/manifest.csv";
  std::ifstream in(manifest);
  std::string line;
  bool header = true;
  while (in && std::getline(in, line)) {
    if (header) {
      header = false;
      continue;
    }
    const std::string name = line.substr(0, line.find(','));
    // Only NTU-style names: never a path that leaves the folder.
    if (name.size() != 20 || name.find('/') != std::string::npos ||
        name.find('.') != std::string::npos)
      continue;
    std::error_code ec;
    fs::remove_all(dir + "/" + name, ec);
  }
  std::error_code ec;
  fs::remove(manifest, ec);
  fs::remove(dir + "/truth.h5", ec);
}

int64_t FileSize(const std::string& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  return ec ? 0 : static_cast<int64_t>(size);
}

}  // namespace

SynthFormat ParseSynthFormat(std::string_view name) {
  if (name == "expose") return SynthFormat::kExpose;
  if (name == "vibe") return SynthFormat::kVibe;
  throw core::UsageError("synth: --format must be expose or vibe, got '" + std::string(name) + "'");
}

std::string_view SynthFormatName(SynthFormat format) {
  return format == SynthFormat::kExpose ? "expose" : "vibe";
}

std::string SynthCorpusOptions::Check() const {
  if (classes < 1 || classes > 120) return "corpus.classes must be in [1, 120]";
  if (per_class < 1) return "corpus.per_class must be >= 1";
  if (seed < 0) return "corpus.seed must be >= 0";
  if (!(fps > 0)) return "corpus.fps must be positive";
  if (min_frames < 2 || max_frames < min_frames)
    return "corpus frames need 2 <= min_frames <= max_frames";
  if (setups < 1 || setups > 999) return "corpus.setups must be in [1, 999]";
  if (performers < 1 || performers > 999) return "corpus.performers must be in [1, 999]";
  if (!(speed_min > 0) || !(speed_max >= speed_min))
    return "corpus speed range must be positive and ordered";
  if (!(amplitude_min >= 0) || !(amplitude_max >= amplitude_min))
    return "corpus amplitude range must be >= 0 and ordered";
  if (!(duration_jitter >= 0 && duration_jitter < 1))
    return "corpus.duration_jitter must be in [0, 1)";
  if (!(height_mean_m - 3 * height_sd_m >= 0.5) || !(height_mean_m + 3 * height_sd_m <= 2.5) ||
      !(height_sd_m >= 0))
    return "corpus heights: mean +- 3 sd must stay within [0.5, 2.5] m";
  if (!(start_pose_deg >= 0)) return "corpus.start_pose_deg must be >= 0";
  return "";
}

std::string SynthOptions::Check() const {
  std::string p;
  if (!(p = corpus.Check()).empty()) return p;
  if (!(p = camera.Check()).empty()) return p;
  if (!(p = corruption.Check()).empty()) return p;
  if (!(p = expose.Check()).empty()) return p;
  if (joblib_variant != "old" && joblib_variant != "new")
    return "vibe.joblib_variant must be old or new, got '" + joblib_variant + "'";
  if (joblib_compress != "none" && joblib_compress != "zlib" && joblib_compress != "gzip")
    return "vibe.compress must be none, zlib or gzip, got '" + joblib_compress + "'";
  if (joblib_compress_level < 1 || joblib_compress_level > 9)
    return "vibe.compress_level must be in [1, 9]";
  if (!(p = vibe.Check()).empty()) return p;
  if (camera.azimuths_deg.size() > 999 || camera.facing_camera.size() > 999)
    return "at most 999 cameras and replications";
  return "";
}

void BindSynthOptions(SynthOptions* o, formats::ConfigBinder* b) {
  SynthCorpusOptions& c = o->corpus;
  b->Bind("corpus.classes", &c.classes, "action classes, 1..120");
  b->Bind("corpus.per_class", &c.per_class, "sequences per class");
  b->Bind("corpus.seed", &c.seed, "same seed -> same bytes, whatever the thread count");
  b->Bind("corpus.fps", &c.fps, "frames per second");
  b->Bind("corpus.min_frames", &c.min_frames, "shortest sequence");
  b->Bind("corpus.max_frames", &c.max_frames, "longest sequence");
  b->Bind("corpus.setups", &c.setups, "setup ids drawn from 1..setups");
  b->Bind("corpus.performers", &c.performers, "performer ids drawn from 1..performers");
  b->Bind("variation.speed_min", &c.speed_min, "tempo factor range, per sequence");
  b->Bind("variation.speed_max", &c.speed_max, "");
  b->Bind("variation.amplitude_min", &c.amplitude_min, "factor on the class amplitudes");
  b->Bind("variation.amplitude_max", &c.amplitude_max, "");
  b->Bind("variation.duration_jitter", &c.duration_jitter, "duration factor in [1-j, 1+j]");
  b->Bind("variation.height_mean_m", &c.height_mean_m, "performer height, fixed per performer");
  b->Bind("variation.height_sd_m", &c.height_sd_m, "");
  b->Bind("variation.start_pose_deg", &c.start_pose_deg, "sd of each body joint's start offset");
  SynthCameraOptions& k = o->camera;
  b->Bind("camera.azimuths_deg", &k.azimuths_deg, "cameras 1, 2, ... around the stage");
  b->Bind("camera.facing_camera", &k.facing_camera,
          "replication r faces camera facing_camera[r-1]");
  b->Bind("camera.facing_jitter_deg", &k.facing_jitter_deg, "sd of the facing direction");
  b->Bind("camera.distance_min_m", &k.distance_min_m, "camera distance range");
  b->Bind("camera.distance_max_m", &k.distance_max_m, "");
  b->Bind("camera.height_min_m", &k.height_min_m, "camera height range");
  b->Bind("camera.height_max_m", &k.height_max_m, "");
  b->Bind("camera.image_width", &k.image_width, "pixels");
  b->Bind("camera.image_height", &k.image_height, "pixels");
  b->Bind("camera.focal_px", &k.focal_px, "real camera focal length, pixels");
  b->Bind("camera.side_view_deg", &k.side_view_deg, "view angle listed as side_view");
  SynthCorruptionOptions& r = o->corruption;
  b->Bind("corruption.body_rotation_sigma_deg", &r.body_rotation_sigma_deg, "per-frame body noise");
  b->Bind("corruption.finger_rotation_sigma_deg", &r.finger_rotation_sigma_deg,
          "per-frame finger noise");
  b->Bind("corruption.finger_twist_probability", &r.finger_twist_probability,
          "tracks with off-axis finger twist");
  b->Bind("corruption.finger_twist_deg", &r.finger_twist_deg, "twist amplitude about the bone");
  b->Bind("corruption.root_sigma_m", &r.root_sigma_m, "root noise across the optical axis");
  b->Bind("corruption.root_depth_sigma_m", &r.root_depth_sigma_m, "root noise along it");
  b->Bind("corruption.outlier_rate", &r.outlier_rate, "fraction of outlier detections");
  b->Bind("corruption.outlier_rotation_deg", &r.outlier_rotation_deg, "");
  b->Bind("corruption.outlier_root_m", &r.outlier_root_m, "");
  b->Bind("corruption.gap_probability", &r.gap_probability, "tracks with dropped detections");
  b->Bind("corruption.gap_max_count", &r.gap_max_count, "");
  b->Bind("corruption.gap_min_frames", &r.gap_min_frames, "");
  b->Bind("corruption.gap_max_frames", &r.gap_max_frames, "");
  b->Bind("corruption.spurious_probability", &r.spurious_probability,
          "sequences with a bystander in the background");
  b->Bind("corruption.spurious_min_frames", &r.spurious_min_frames, "");
  b->Bind("corruption.spurious_depth_m", &r.spurious_depth_m, "");
  b->Bind("corruption.hand_swap_probability", &r.hand_swap_probability,
          "tracks with a left/right hand swap");
  b->Bind("corruption.hand_swap_min_frames", &r.hand_swap_min_frames, "");
  b->Bind("corruption.hand_swap_max_frames", &r.hand_swap_max_frames, "");
  b->Bind("corruption.shuffle_detections", &r.shuffle_detections, "random detector order");
  ExposeWriterOptions& e = o->expose;
  b->Bind("expose.focal_length_px", &e.focal_length_px, "ExPose's camera focal length");
  b->Bind("expose.sensor_width_mm", &e.sensor_width_mm, "");
  b->Bind("expose.bbox_scale", &e.bbox_scale, "");
  b->Bind("expose.deflate_level", &e.deflate_level, "zlib level (NumPy's is 6)");
  b->Bind("expose.write_v_shaped", &e.write_v_shaped, "0-d object array v_shaped");
  b->Bind("expose.image_extension", &e.image_extension, "");
  VibeWriterOptions& v = o->vibe;
  b->Bind("vibe.joblib_variant", &o->joblib_variant, "old: protocol 3 (joblib 0.14); new: 4");
  b->Bind("vibe.compress", &o->joblib_compress, "none (VIBE's bytes) | zlib | gzip");
  b->Bind("vibe.compress_level", &o->joblib_compress_level, "1..9");
  b->Bind("vibe.min_track_frames", &v.min_track_frames, "VIBE drops shorter tracks");
  b->Bind("vibe.new_track_after_gap", &v.new_track_after_gap, "gap that starts a new track id");
  b->Bind("vibe.bbox_scale", &v.bbox_scale, "");
  b->Bind("vibe.write_vertices", &v.write_vertices, "verts with 6890 rows (else 0)");
}

std::vector<SynthSequencePlan> PlanSynthCorpus(const SynthOptions& options,
                                               const std::vector<SynthClass>& classes) {
  const SynthCorpusOptions& c = options.corpus;
  const int cameras = static_cast<int>(options.camera.azimuths_deg.size());
  const int replications = static_cast<int>(options.camera.facing_camera.size());
  std::vector<SynthSequencePlan> plans;
  std::set<std::string> names;
  for (size_t label = 0; label < classes.size(); ++label) {
    for (int k = 0; k < c.per_class; ++k) {
      SynthSequencePlan p;
      p.index = static_cast<int>(plans.size());
      p.label = static_cast<int>(label);
      p.camera = k % cameras + 1;
      p.replication = (k / cameras) % replications + 1;
      // Every sequence its own setup and performer (as NTU spreads each class
      // over many performers), redrawn on a name clash.
      SynthRng rng(DeriveSeed(c.seed, label * 100003 + k, kPlanStream));
      for (int attempt = 0;; ++attempt) {
        p.setup = rng.UniformInt(1, c.setups);
        p.performer = rng.UniformInt(1, c.performers);
        p.name = prep::FormatNtuName(
            {p.setup, p.camera, p.performer, p.replication, classes[label].source_id});
        if (!names.count(p.name)) break;
        if (attempt > 1000)
          throw core::UsageError(
              "synth: cannot give every sequence a unique name; raise "
              "corpus.setups or corpus.performers");
      }
      names.insert(p.name);
      plans.push_back(p);
    }
  }
  return plans;
}

std::string SynthManifestHeader() {
  return "name,label,class_name,source_id,actors,frames,setup,camera,performer,replication,"
         "front_view,view_angle_deg,side_view,contact,min_actor_distance_m,detections,"
         "camera_position,camera_from_world,defects";
}

std::string SynthManifestLine(const SynthManifestRow& r) {
  std::ostringstream out;
  bool side = false;
  for (const auto& d : r.defects) side = side || d.kind == "side_view";
  out << r.name << ',' << r.label << ',' << r.class_name << ',' << r.source_id << ',' << r.actors
      << ',' << r.frames << ',' << r.setup << ',' << r.camera << ',' << r.performer << ','
      << r.replication << ',' << (r.front_view ? 1 : 0) << ',' << Fmt(r.view_angle_deg, 2) << ','
      << (side ? 1 : 0) << ',' << (r.contact ? 1 : 0) << ','
      << (r.min_actor_distance_m < 0 ? std::string("") : Fmt(r.min_actor_distance_m, 4)) << ','
      << r.detections << ',';
  for (int k = 0; k < 3; ++k) out << (k ? " " : "") << Fmt(r.camera_position[k], 6);
  out << ',';
  for (int k = 0; k < 9; ++k) out << (k ? " " : "") << Fmt(r.camera_from_world[k], 9);
  out << ',';
  for (size_t i = 0; i < r.defects.size(); ++i) {
    const SynthDefect& d = r.defects[i];
    out << (i ? ";" : "") << d.kind << ':' << d.person << ':' << d.first_frame << ':'
        << d.last_frame;
    if (d.kind == "side_view" || d.kind == "finger_twist") out << ':' << Fmt(d.value, 2);
  }
  return out.str();
}

SynthSequence MakeSynthSequence(const SynthOptions& options, const std::vector<SynthClass>& classes,
                                const SynthSequencePlan& plan) {
  const SynthCorpusOptions& c = options.corpus;
  const SynthClass& action = classes.at(plan.label);
  SynthRng rng(DeriveSeed(c.seed, plan.index, kPerformanceStream));

  SynthPerformance perf;
  perf.fps = c.fps;
  perf.speed = rng.Uniform(c.speed_min, c.speed_max);
  perf.amplitude = rng.Uniform(c.amplitude_min, c.amplitude_max);
  const double jitter = rng.Uniform(1.0 - c.duration_jitter, 1.0 + c.duration_jitter);
  perf.num_frames =
      std::clamp(static_cast<int>(std::lround(action.duration_s * c.fps / perf.speed * jitter)),
                 c.min_frames, c.max_frames);
  perf.heights_m[0] = PerformerHeight(c, plan.performer);
  perf.heights_m[1] =
      std::clamp(rng.Normal(c.height_mean_m, c.height_sd_m), c.height_mean_m - 3 * c.height_sd_m,
                 c.height_mean_m + 3 * c.height_sd_m);
  const SynthCameraOptions& co = options.camera;
  const int facing = co.facing_camera[plan.replication - 1];
  const double facing_deg = co.azimuths_deg[facing - 1] + rng.Normal(0.0, co.facing_jitter_deg);
  perf.stage_yaw_rad = facing_deg * kDeg;
  perf.phase_rad = rng.Uniform(0.0, 2 * M_PI);
  for (int a = 0; a < action.num_actors; ++a) {
    perf.start_pose[a].resize(3 * smplh52::kNumBodyJoints);
    for (double& v : perf.start_pose[a]) v = rng.Normal(0.0, c.start_pose_deg * kDeg);
  }
  const std::vector<SynthActorMotion> actors = PerformSynthClass(action, perf);

  SynthRng cam_rng(DeriveSeed(c.seed, plan.index, kCameraStream));
  const double azimuth = co.azimuths_deg[plan.camera - 1];
  SynthCamera camera =
      MakeSynthCamera(azimuth, cam_rng.Uniform(co.distance_min_m, co.distance_max_m),
                      cam_rng.Uniform(co.height_min_m, co.height_max_m), co);
  camera.view_angle_deg = WrapDegrees(facing_deg - azimuth);

  SynthSequence s;
  s.observation = ObserveSynthSequence(actors, camera, c.fps, options.corruption, co.side_view_deg,
                                       DeriveSeed(c.seed, plan.index, kCorruptionStream));

  core::Sequence& t = s.truth;
  t.name = plan.name;
  t.label = plan.label;
  t.num_frames = perf.num_frames;
  t.fps = c.fps;
  t.setup = plan.setup;
  t.camera = plan.camera;
  t.performer = plan.performer;
  t.replication = plan.replication;
  for (const SynthActorMotion& m : actors) t.actors.push_back(TruthActor(m, perf.num_frames));
  t.splits["cross_subject"] = prep::IsNtuTrainingPerformer(plan.performer) ? 0 : 1;
  t.splits["cross_setup"] = plan.setup % 2 == 0 ? 0 : 1;

  SynthManifestRow& row = s.row;
  row.name = plan.name;
  row.label = plan.label;
  row.class_name = action.name;
  row.source_id = action.source_id;
  row.actors = action.num_actors;
  row.frames = perf.num_frames;
  row.setup = plan.setup;
  row.camera = plan.camera;
  row.performer = plan.performer;
  row.replication = plan.replication;
  row.front_view = plan.camera == facing;
  row.view_angle_deg = camera.view_angle_deg;
  row.contact = action.contact;
  row.min_actor_distance_m = MinActorDistance(t, smplh52::kNumJoints);
  row.detections = static_cast<int64_t>(s.observation.detections.size());
  row.camera_position = camera.position;
  row.camera_from_world = camera.camera_from_world;
  row.defects = s.observation.defects;
  return s;
}

namespace {

core::Dataset EmptyTruth(const std::vector<SynthClass>& classes) {
  core::Dataset d;
  d.skeleton = core::MakeSkeleton(core::Topology::kSmplh52);
  for (const SynthClass& k : classes) {
    d.class_names.push_back(k.name);
    d.class_source_ids.push_back(k.source_id);
  }
  return d;
}

void CheckOptions(const SynthOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) throw core::UsageError("synth: " + problem);
}

}  // namespace

core::Dataset MakeSynthTruth(const SynthOptions& options) {
  CheckOptions(options);
  const std::vector<SynthClass> classes = MakeSynthClasses(options.corpus.classes);
  const std::vector<SynthSequencePlan> plans = PlanSynthCorpus(options, classes);
  core::Dataset d = EmptyTruth(classes);
  d.sequences.resize(plans.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, plans.size(), 1),
                    [&](const tbb::blocked_range<size_t>& range) {
                      for (size_t i = range.begin(); i != range.end(); ++i)
                        d.sequences[i] = MakeSynthSequence(options, classes, plans[i]).truth;
                    });
  return d;
}

SynthSummary WriteSynthCorpus(const SynthOptions& options_in, SynthFormat format,
                              const std::string& out_dir, bool force,
                              const core::Provenance& provenance) {
  SynthOptions options = options_in;
  CheckOptions(options);
  options.vibe.joblib = options.joblib_variant == "new" ? formats::JoblibWriteOptions::Joblib12()
                                                        : formats::JoblibWriteOptions::Joblib014();
  options.vibe.joblib.compression =
      options.joblib_compress == "zlib"   ? formats::JoblibCompression::kZlib
      : options.joblib_compress == "gzip" ? formats::JoblibCompression::kGzip
                                          : formats::JoblibCompression::kNone;
  options.vibe.joblib.compression_level = options.joblib_compress_level;
  std::error_code ec;
  if (fs::exists(out_dir, ec)) {
    if (!fs::is_directory(out_dir, ec))
      throw core::UsageError("synth: --out '" + out_dir + "' exists and is not a folder");
    if (!DirectoryIsEmpty(out_dir)) {
      if (!force)
        throw core::UsageError("synth: --out '" + out_dir +
                               "' is not empty; pass --force to write into it anyway");
      RemovePreviousCorpus(out_dir);
    }
  }
  prep::MakeDirectories(out_dir);

  const std::vector<SynthClass> classes = MakeSynthClasses(options.corpus.classes);
  const std::vector<SynthSequencePlan> plans = PlanSynthCorpus(options, classes);
  core::Dataset truth = EmptyTruth(classes);
  truth.sequences.resize(plans.size());
  std::vector<SynthManifestRow> rows(plans.size());
  std::vector<int64_t> files(plans.size(), 0), bytes(plans.size(), 0);

  core::ProgressBarOptions bar_options;
  bar_options.label = "synth";
  bar_options.total = static_cast<int64_t>(plans.size());
  core::ProgressBar bar(bar_options);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, plans.size(), 1), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i) {
          SynthSequence s = MakeSynthSequence(options, classes, plans[i]);
          const std::string video_dir = out_dir + "/" + plans[i].name;
          if (format == SynthFormat::kExpose) {
            const ExposeWriteStats st =
                WriteExposeVideo(video_dir, plans[i].name, s.observation, options.expose);
            files[i] = st.files;
            bytes[i] = st.bytes;
          } else {
            prep::MakeDirectories(video_dir);
            bytes[i] = WriteVibeVideo(video_dir + "/vibe_output.pkl", s.observation, options.vibe);
            files[i] = 1;
          }
          truth.sequences[i] = std::move(s.truth);
          rows[i] = std::move(s.row);
          bar.Increment();
        }
      });
  bar.Finish();

  truth.provenance = provenance;
  truth.provenance.source = "synth";
  const std::string truth_path = out_dir + "/truth.h5";
  formats::WriteDataset(truth_path, truth);

  std::string manifest = SynthManifestHeader() + "\n";
  for (const SynthManifestRow& r : rows) manifest += SynthManifestLine(r) + "\n";
  formats::WriteFileAtomic(out_dir + "/manifest.csv",
                           reinterpret_cast<const uint8_t*>(manifest.data()), manifest.size());

  SynthSummary summary;
  summary.sequences = static_cast<int>(plans.size());
  for (size_t i = 0; i < plans.size(); ++i) {
    summary.frames += rows[i].frames;
    summary.detections += rows[i].detections;
    summary.files += files[i];
    summary.bytes += bytes[i];
  }
  summary.bytes += FileSize(truth_path) + static_cast<int64_t>(manifest.size());
  return summary;
}

}  // namespace dsag::synth
