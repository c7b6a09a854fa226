// Read throughput of the dataset file (formats/dataset.h).
//
//   dataset_read_bench --make=FILE [--frames=N] [--chunk_frames=K]
//       writes a realistic dataset of at least N frames (smplh52, one or two
//       actors, smooth motion plus sensor noise) and prints its size
//   dataset_read_bench --once=FILE
//       reads all of /frames/joints once (open included) and prints seconds
//   dataset_read_bench --file=FILE [benchmark flags]
//       Google Benchmark: all joints (ours), the same with one plain H5Dread
//       (what h5py does), and random single sequences
//
// bench/dataset_read_vs_h5py.sh runs these side by side with h5py.
#include <benchmark/benchmark.h>
#include <hdf5.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "core/skeleton.h"
#include "formats/dataset.h"
#include "formats/hdf5_handle.h"

namespace {

using dsag::core::ActorMotion;
using dsag::core::Dataset;
using dsag::core::Sequence;

// Motion that compresses like real estimator output: every joint follows a
// few slow sinusoids around its rest position, plus ~2 mm of noise.
ActorMotion MakeActor(int frames, int joints, std::mt19937& rng) {
  std::uniform_real_distribution<float> phase(0.0f, 6.2831853f);
  std::uniform_real_distribution<float> speed(0.02f, 0.12f);
  std::normal_distribution<float> noise(0.0f, 0.002f);
  ActorMotion a;
  a.joints.resize(static_cast<size_t>(frames) * joints * 3);
  a.rotations_6d.resize(static_cast<size_t>(frames) * joints * 6);
  a.root.resize(static_cast<size_t>(frames) * 3);
  a.valid.assign(frames, 1);
  a.rest_offsets.resize(static_cast<size_t>(joints) * 3);
  std::vector<float> p(joints * 3), w(joints * 3), base(joints * 3);
  for (int k = 0; k < joints * 3; ++k) {
    p[k] = phase(rng);
    w[k] = speed(rng);
    base[k] = 0.05f * (k % 7) - 0.1f;
    a.rest_offsets[k] = base[k];
  }
  const float drift = speed(rng);
  for (int t = 0; t < frames; ++t) {
    for (int c = 0; c < 3; ++c) a.root[t * 3 + c] = 0.5f * std::sin(drift * t + c) + noise(rng);
    for (int k = 0; k < joints * 3; ++k)
      a.joints[(static_cast<size_t>(t) * joints * 3) + k] =
          base[k] + 0.15f * std::sin(w[k] * t + p[k]) + noise(rng);
    for (int j = 0; j < joints; ++j) {
      const float angle = 0.4f * std::sin(w[j * 3] * t + p[j * 3]) + 0.01f * noise(rng);
      const float c = std::cos(angle), s = std::sin(angle);
      const float r[6] = {c, -s, s, c, 0.0f, 0.0f};  // About z: [R00,R01,R10,R11,R20,R21].
      std::memcpy(&a.rotations_6d[(static_cast<size_t>(t) * joints + j) * 6], r, sizeof(r));
    }
  }
  return a;
}

int Make(const std::string& path, int64_t frames, int64_t chunk_frames) {
  Dataset d;
  d.skeleton = dsag::core::MakeSkeleton(dsag::core::Topology::kSmplh52);
  const int J = d.skeleton.num_joints();
  for (int c = 0; c < 10; ++c) {
    d.class_names.push_back("class " + std::to_string(c));
    d.class_source_ids.push_back(c + 1);
  }
  d.provenance.source = "synth";
  d.provenance.command_line = "dataset_read_bench --make";
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> length(40, 300);  // NTU-like lengths at 30 fps.
  int64_t total = 0;
  for (int i = 0; total < frames; ++i) {
    Sequence s;
    char name[32];
    std::snprintf(name, sizeof(name), "S%03dC001P%03dR001A%03d", i % 32 + 1, i % 106 + 1,
                  i % 10 + 1);
    s.name = std::string(name) + "_" + std::to_string(i);
    s.label = i % 10;
    s.num_frames = length(rng);
    s.actors.push_back(MakeActor(s.num_frames, J, rng));
    if (i % 7 == 0) s.actors.push_back(MakeActor(s.num_frames, J, rng));  // Mutual classes.
    s.splits["xsub"] = static_cast<uint8_t>(i % 3 == 0);
    total += s.num_frames;
    d.sequences.push_back(std::move(s));
  }
  dsag::formats::DatasetWriteOptions options;
  options.chunk_frames = chunk_frames;
  const auto start = std::chrono::steady_clock::now();
  dsag::formats::WriteDataset(path, d, options);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double raw = static_cast<double>(total) * d.MaxActors() * J * 3 * 4;
  std::printf(
      "wrote %s: %zu sequences, %lld frames, chunk_frames %lld, %.1f MB on disk "
      "(joints alone %.1f MB raw), %.1f s\n",
      path.c_str(), d.sequences.size(), static_cast<long long>(total),
      static_cast<long long>(chunk_frames), std::filesystem::file_size(path) / 1e6, raw / 1e6,
      seconds);
  return 0;
}

int Once(const std::string& path) {
  const auto start = std::chrono::steady_clock::now();
  const dsag::formats::DatasetReader reader(path);
  const std::vector<float> joints = reader.ReadAllJoints();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%.4f %zu\n", seconds, joints.size());
  return 0;
}

void BM_ReadAllJoints(benchmark::State& state, const std::string& path) {
  int64_t bytes = 0;
  for (auto _ : state) {
    const dsag::formats::DatasetReader reader(path);
    const std::vector<float> joints = reader.ReadAllJoints();
    benchmark::DoNotOptimize(joints.data());
    bytes += static_cast<int64_t>(joints.size() * sizeof(float));
  }
  state.SetBytesProcessed(bytes);
}

// The way h5py reads f['frames/joints'][...]: one H5Dread into one buffer.
void BM_ReadAllJointsOneH5Dread(benchmark::State& state, const std::string& path) {
  int64_t bytes = 0;
  for (auto _ : state) {
    auto lock = dsag::formats::h5::Lock();
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t set = H5Dopen2(file, "/frames/joints", H5P_DEFAULT);
    const hid_t space = H5Dget_space(set);
    const size_t n = static_cast<size_t>(H5Sget_simple_extent_npoints(space));
    std::vector<float> joints(n);
    if (H5Dread(set, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, joints.data()) < 0)
      state.SkipWithError("H5Dread failed");
    benchmark::DoNotOptimize(joints.data());
    H5Sclose(space);
    H5Dclose(set);
    H5Fclose(file);
    bytes += static_cast<int64_t>(n * sizeof(float));
  }
  state.SetBytesProcessed(bytes);
}

void BM_ReadRandomSequence(benchmark::State& state, const std::string& path) {
  const dsag::formats::DatasetReader reader(path);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int64_t> pick(0, reader.num_sequences() - 1);
  for (auto _ : state) {
    const auto s = reader.ReadSequence(pick(rng));
    benchmark::DoNotOptimize(s.actors.data());
  }
  state.SetItemsProcessed(state.iterations());
}

std::string Flag(int argc, char** argv, const std::string& name) {
  const std::string prefix = "--" + name + "=";
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], prefix.c_str(), prefix.size()) == 0) return argv[i] + prefix.size();
  return "";
}

}  // namespace

int main(int argc, char** argv) {
  if (const std::string make = Flag(argc, argv, "make"); !make.empty()) {
    const std::string frames = Flag(argc, argv, "frames");
    const std::string chunk = Flag(argc, argv, "chunk_frames");
    return Make(make, frames.empty() ? 20000 : std::atoll(frames.c_str()),
                chunk.empty() ? dsag::formats::DatasetWriteOptions().chunk_frames
                              : std::atoll(chunk.c_str()));
  }
  if (const std::string once = Flag(argc, argv, "once"); !once.empty()) return Once(once);
  const std::string path = Flag(argc, argv, "file");
  if (path.empty()) {
    std::fprintf(stderr,
                 "usage: %s --make=FILE [--frames=N] [--chunk_frames=K] | --once=FILE | "
                 "--file=FILE [benchmark flags]\n",
                 argv[0]);
    return 2;
  }
  benchmark::RegisterBenchmark("ReadAllJoints/dsag", BM_ReadAllJoints, path)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("ReadAllJoints/one_H5Dread", BM_ReadAllJointsOneH5Dread, path)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("ReadSequence/random", BM_ReadRandomSequence, path)
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
