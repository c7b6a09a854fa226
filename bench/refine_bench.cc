// Refinement speed and quality (refine/).
//
//   refine_bench [--benchmark_filter=...]
//     Google Benchmark: frames/s of RefineActor on one core for one-actor
//     smplh52 (52-joint) tracks of 50, 100, 200 and 400 frames (ceres and both
//     baselines), and of RefineDataset over a 32-track corpus on 1 and 2
//     threads (the thread scaling).
//   refine_bench --quality [--tracks N] [--frames T] [--seed S]
//                [--config configs/refine.yaml] [--set key=value ...]
//     The quality table raw / savgol / one-euro / ceres on a synthetic noisy
//     corpus (refine/synthetic.h, default noise), as Markdown: errors against
//     the truth on the observed frames (refine/evaluation.h), the error on the
//     filled gap frames, and frames/s.
//   refine_bench --quality --synth [--classes C] [--per-class K] [--seed S] ...
//     The same table on the `dsag synth` corpus (synth/corpus.h) with its
//     default noise model: every actor's detections, associated by the
//     generator's own person ids (no tracking error), brought from the camera
//     into the world frame, against the corpus truth.
#include <benchmark/benchmark.h>

#include <time.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/kinematics.h"
#include "core/rotation.h"
#include "core/skeleton.h"
#include "formats/config.h"
#include "synth/corpus.h"
#include "refine/evaluation.h"
#include "refine/refiner.h"
#include "refine/synthetic.h"

namespace {

using dsag::refine::RefineOptions;
using dsag::refine::SyntheticTrack;
using dsag::refine::SyntheticTrackOptions;

const dsag::core::Skeleton& Smplh52() {
  static const dsag::core::Skeleton s = dsag::core::MakeSkeleton(dsag::core::Topology::kSmplh52);
  return s;
}

SyntheticTrack Track(int64_t frames, uint32_t seed) {
  SyntheticTrackOptions o;
  o.num_frames = frames;
  o.seed = seed;
  // One 8-frame gap in the middle, as trackers leave them.
  o.gap_start = frames / 2;
  o.gap_frames = 8;
  return dsag::refine::MakeSyntheticTrack(Smplh52(), o);
}

void BM_RefineActor(benchmark::State& state, const char* method) {
  const SyntheticTrack track = Track(state.range(0), 11);
  RefineOptions options;
  options.method = method;
  int64_t frames = 0;
  for (auto _ : state) {
    dsag::core::ActorMotion m = track.observed;
    const auto s = dsag::refine::RefineActor(Smplh52(), &m, options);
    benchmark::DoNotOptimize(s.final_cost);
    frames += state.range(0);
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
// Rates are per CPU second of the benchmark thread (frames/s per core).
BENCHMARK_CAPTURE(BM_RefineActor, ceres, "ceres")
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(400)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RefineActor, savgol, "savgol")->Arg(100)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RefineActor, one_euro, "one-euro")->Arg(100)->Unit(benchmark::kMillisecond);

void BM_RefineCorpus(benchmark::State& state) {
  dsag::core::Dataset corpus;
  corpus.skeleton = Smplh52();
  corpus.class_names = {"a"};
  corpus.class_source_ids = {1};
  for (uint32_t i = 0; i < 32; ++i) {
    dsag::core::Sequence s;
    s.name = "S001C001P001R001A" + std::to_string(100 + i);
    s.label = 0;
    s.num_frames = 100;
    s.actors.push_back(Track(100, 100 + i).observed);
    corpus.sequences.push_back(std::move(s));
  }
  RefineOptions options;
  options.threads = static_cast<int>(state.range(0));
  int64_t frames = 0;
  for (auto _ : state) {
    dsag::core::Dataset d = corpus;
    const auto report = dsag::refine::RefineDataset(&d, options);
    frames += report.frames;
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RefineCorpus)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// CPU seconds of the calling thread: the per-core cost, whatever else the
// machine runs.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// YAML text for one dotted key (ConfigBinder's nesting).
std::string NestedYaml(const std::string& key, const std::string& value) {
  std::string yaml, indent;
  size_t start = 0;
  for (size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
    yaml += indent + key.substr(start, dot - start) + ":\n";
    indent += "  ";
  }
  return yaml + indent + key.substr(start) + ": " + value + "\n";
}

struct EvalTrack {
  dsag::core::ActorMotion truth;
  dsag::core::ActorMotion observed;
};

// Actor tracks of the synth corpus, in the world frame of its truth.
std::vector<EvalTrack> SynthTracks(int classes, int per_class, int seed) {
  dsag::synth::SynthOptions options;
  options.corpus.classes = classes;
  options.corpus.per_class = per_class;
  options.corpus.seed = seed;
  const auto catalogue = dsag::synth::MakeSynthClasses(classes);
  const auto& s52 = dsag::core::Smplh52FromSmplx55();
  const int J = 52;
  std::vector<EvalTrack> out;
  for (const auto& plan : dsag::synth::PlanSynthCorpus(options, catalogue)) {
    const dsag::synth::SynthSequence seq = dsag::synth::MakeSynthSequence(options, catalogue, plan);
    const auto& obs = seq.observation;
    const double* Rcw = obs.camera.camera_from_world.data();
    const double* c = obs.camera.position.data();
    const int64_t T = obs.num_frames;
    for (size_t p = 0; p < seq.truth.actors.size(); ++p) {
      EvalTrack t;
      t.truth = seq.truth.actors[p];
      std::vector<double> R(static_cast<size_t>(T) * J * 9), root(T * 3, 0.0),
          joints(static_cast<size_t>(T) * J * 3, 0.0);
      for (int64_t f = 0; f < T; ++f)
        for (int j = 0; j < J; ++j)
          for (int k = 0; k < 9; ++k) R[(f * J + j) * 9 + k] = (k % 4 == 0) ? 1.0 : 0.0;
      std::vector<uint8_t> valid(T, 0);
      for (const auto& d : obs.detections) {
        if (d.person != static_cast<int>(p) || d.frame < 0 || d.frame >= T) continue;
        const int64_t f = d.frame;
        valid[f] = 1;
        // x_world = Rcw^T x_camera + c; the root's rotation likewise.
        auto to_world = [&](const double* x, double* y) {
          for (int r = 0; r < 3; ++r)
            y[r] = Rcw[r] * x[0] + Rcw[3 + r] * x[1] + Rcw[6 + r] * x[2] + c[r];
        };
        for (int j = 0; j < J; ++j) {
          double* Rj = R.data() + (f * J + j) * 9;
          for (int k = 0; k < 9; ++k) Rj[k] = d.rotations[9 * s52[j] + k];
          const double x[3] = {d.joints[3 * s52[j]] + d.transl[0],
                               d.joints[3 * s52[j] + 1] + d.transl[1],
                               d.joints[3 * s52[j] + 2] + d.transl[2]};
          to_world(x, joints.data() + (f * J + j) * 3);
        }
        double Rt[9], world[9];
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) Rt[3 * a + b] = Rcw[3 * b + a];
        dsag::core::MultiplyRotations(Rt, R.data() + f * J * 9, world);
        std::copy(world, world + 9, R.data() + f * J * 9);
        to_world(d.transl.data(), root.data() + 3 * f);
      }
      std::vector<double> sixd(static_cast<size_t>(T) * J * 6);
      dsag::core::RotationMatricesToSixd(R.data(), T * J, sixd.data());
      t.observed.rotations_6d.assign(sixd.begin(), sixd.end());
      t.observed.root.assign(root.begin(), root.end());
      t.observed.joints.assign(joints.begin(), joints.end());
      t.observed.valid = valid;
      t.observed.rest_offsets = t.truth.rest_offsets;
      out.push_back(std::move(t));
    }
  }
  return out;
}

int Quality(int argc, char** argv) {
  int tracks = 24;
  bool synth = false;
  int classes = 20, per_class = 3;
  dsag::refine::EvaluationOptions eval;
  int64_t frames = 150;
  uint32_t seed = 1;
  RefineOptions base;
  dsag::formats::ConfigBinder binder;
  base.Bind(&binder);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--quality") continue;
    if (a == "--synth")
      synth = true;
    else if (a == "--classes")
      classes = std::stoi(next());
    else if (a == "--per-class")
      per_class = std::stoi(next());
    else if (a == "--tracks")
      tracks = std::stoi(next());
    else if (a == "--min-finger-range")
      eval.min_finger_range_deg = std::stod(next());
    else if (a == "--frames")
      frames = std::stoll(next());
    else if (a == "--seed")
      seed = static_cast<uint32_t>(std::stoul(next()));
    else if (a == "--config")
      binder.LoadFile(next());
    else if (a == "--set") {
      const std::string kv = next();
      const size_t eq = kv.find('=');
      if (eq == std::string::npos) throw std::runtime_error("--set needs key=value");
      binder.LoadString(NestedYaml(kv.substr(0, eq), kv.substr(eq + 1)), "--set");
    } else {
      throw std::runtime_error("unknown argument " + a);
    }
  }
  std::vector<EvalTrack> corpus;
  if (synth) {
    corpus = SynthTracks(classes, per_class, static_cast<int>(seed));
    int64_t total = 0;
    for (const auto& t : corpus) total += static_cast<int64_t>(t.truth.valid.size());
    std::printf(
        "corpus: dsag synth, %d classes x %d sequences, seed %u: %zu actor tracks, %lld "
        "frames; default noise model (synth/corruption.h)\n\n",
        classes, per_class, seed, corpus.size(), static_cast<long long>(total));
  } else {
    SyntheticTrackOptions so;
    for (int i = 0; i < tracks; ++i) {
      so.num_frames = frames;
      so.seed = seed + i;
      // Every other track has a 20-frame gap; every track has random misses.
      so.gap_start = i % 2 == 0 ? frames / 3 : -1;
      so.gap_frames = 20;
      SyntheticTrack t = dsag::refine::MakeSyntheticTrack(Smplh52(), so);
      corpus.push_back({std::move(t.truth), std::move(t.observed)});
    }
    std::printf(
        "corpus: %d tracks x %lld frames, smplh52, seed %u; noise: body %.1f deg, "
        "fingers %.1f deg, root %.0f mm, outliers %.1f%% at %.0f deg, misses %.0f%% (+ a "
        "20-frame gap in every other track)\n\n",
        tracks, static_cast<long long>(frames), seed, so.rotation_noise_deg, so.finger_noise_deg,
        so.root_noise_m * 1000, so.outlier_rate * 100, so.outlier_deg, so.drop_rate * 100);
  }
  std::printf(
      "| method | mpjpe_mm | accel_error_mm | finger_off_axis_deg | axis_error_deg | "
      "gap_mpjpe_mm | frames/s per core (CPU time) |\n|---|---|---|---|---|---|---|\n");
  int64_t hinges = 0, fingers = 0;
  for (const char* method : {"raw", "savgol", "one-euro", "ceres"}) {
    dsag::refine::ErrorAccumulator observed, gaps;
    double seconds = 0;
    int64_t solved = 0;
    for (const EvalTrack& t : corpus) {
      dsag::core::ActorMotion m = t.observed;
      if (std::strcmp(method, "raw") != 0) {
        RefineOptions o = base;
        o.method = method;
        const double start = ThreadCpuSeconds();
        dsag::refine::RefineActor(Smplh52(), &m, o);
        seconds += ThreadCpuSeconds() - start;
        solved += static_cast<int64_t>(m.valid.size());
      }
      observed.Add(
          dsag::refine::CompareActor(Smplh52(), m, t.truth, t.observed.valid.data(), eval));
      std::vector<uint8_t> missed(t.observed.valid.size());
      for (size_t f = 0; f < missed.size(); ++f) missed[f] = !t.observed.valid[f];
      gaps.Add(dsag::refine::CompareActor(Smplh52(), m, t.truth, missed.data(), eval));
    }
    const auto e = observed.Mean();
    const auto g = gaps.Mean();
    const std::string gap = g.frames > 0 ? std::to_string(g.mpjpe_mm).substr(0, 6) : "n/a";
    const std::string rate =
        solved > 0 ? std::to_string(static_cast<int64_t>(solved / seconds)) : "";
    std::printf("| %s | %.2f | %.2f | %.2f | %.2f | %s | %s |\n", method, e.mpjpe_mm,
                e.accel_error_mm, e.finger_off_axis_deg, e.axis_error_deg, gap.c_str(),
                rate.c_str());
    hinges = e.hinge_joints;
    fingers = e.finger_joints;
  }
  std::printf(
      "\naxis_error_deg over the %lld of %lld finger joints whose truth bends by at least "
      "%.0f degrees (--min-finger-range); errors on the frames the estimator saw, "
      "gap_mpjpe_mm on those it missed.\n",
      static_cast<long long>(hinges), static_cast<long long>(fingers), eval.min_finger_range_deg);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quality") == 0) {
      try {
        return Quality(argc, argv);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "refine_bench: %s\n", e.what());
        return 1;
      }
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
