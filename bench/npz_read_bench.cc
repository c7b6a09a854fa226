// Read throughput of formats/npy.h on a ~52 MB float32 joints array
// (1313 x 64 x 52 x 3), as a plain .npy and in STORED and DEFLATED .npz.
// Throughput counts array bytes, not file bytes. The files are written on
// start to $DSAG_BENCH_DIR (default: <tmp>/dsag_npz_bench) and left there so
// other readers (e.g. NumPy's np.load) can be timed on the same bytes.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/npy.h"

namespace {

namespace fs = std::filesystem;
using dsag::formats::NpyArray;
using dsag::formats::NpzArchive;

const std::vector<int64_t> kShape = {1313, 64, 52, 3};

struct Files {
  std::string npy, stored, deflated;
  size_t array_bytes = 0;
};

// Smooth joint-like trajectories plus millimetre noise from a fixed LCG, so
// deflate sees data about as compressible as real motion.
NpyArray MakeJoints() {
  size_t n = 1;
  for (int64_t d : kShape) n *= static_cast<size_t>(d);
  std::vector<float> values(n);
  uint32_t state = 12345;
  for (size_t i = 0; i < n; ++i) {
    state = state * 1664525u + 1013904223u;
    const double noise = (static_cast<double>(state >> 8) / 16777216.0 - 0.5) * 1e-3;
    const size_t frame = (i / (52 * 3)) % 64, coord = i % (52 * 3);
    values[i] = static_cast<float>(std::sin(0.1 * frame + 0.37 * coord) * 0.5 + noise);
  }
  return NpyArray::FromFloat(kShape, values);
}

const Files& GetFiles() {
  static const Files files = [] {
    const char* env = std::getenv("DSAG_BENCH_DIR");
    const fs::path dir = env ? fs::path(env) : fs::temp_directory_path() / "dsag_npz_bench";
    fs::create_directories(dir);
    Files f;
    f.npy = (dir / "joints.npy").string();
    f.stored = (dir / "joints_stored.npz").string();
    f.deflated = (dir / "joints_deflated.npz").string();
    NpzArchive archive;
    archive["joints"] = MakeJoints();
    f.array_bytes = archive["joints"].data.size();
    dsag::formats::WriteNpy(f.npy, archive["joints"]);
    dsag::formats::WriteNpz(f.stored, archive, false);
    dsag::formats::WriteNpz(f.deflated, archive, true);
    std::fprintf(stderr, "array %zu bytes; %s %ju, %s %ju, %s %ju bytes\n", f.array_bytes,
                 f.npy.c_str(), fs::file_size(f.npy), f.stored.c_str(), fs::file_size(f.stored),
                 f.deflated.c_str(), fs::file_size(f.deflated));
    return f;
  }();
  return files;
}

void Report(benchmark::State& state) {
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(GetFiles().array_bytes));
}

// From disk (page cache warm after the first iteration): file read + parse.
void BM_ReadNpy(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(dsag::formats::ReadNpy(GetFiles().npy));
  Report(state);
}

void BM_ReadNpzStored(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(dsag::formats::ReadNpz(GetFiles().stored));
  Report(state);
}

void BM_ReadNpzDeflated(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(dsag::formats::ReadNpz(GetFiles().deflated));
  Report(state);
}

// From memory: parsing alone (CRC-32, inflate, copy).
void BM_ParseNpzStored(benchmark::State& state) {
  const std::vector<uint8_t> bytes = dsag::formats::ReadFileBytes(GetFiles().stored);
  for (auto _ : state) {
    benchmark::DoNotOptimize(dsag::formats::ParseNpz(bytes.data(), bytes.size(), "stored"));
  }
  Report(state);
}

void BM_ParseNpzDeflated(benchmark::State& state) {
  const std::vector<uint8_t> bytes = dsag::formats::ReadFileBytes(GetFiles().deflated);
  for (auto _ : state) {
    benchmark::DoNotOptimize(dsag::formats::ParseNpz(bytes.data(), bytes.size(), "deflated"));
  }
  Report(state);
}

// Reading plus the conversion most callers do next.
void BM_ReadNpyToFloat(benchmark::State& state) {
  for (auto _ : state) {
    benchmark::DoNotOptimize(dsag::formats::ReadNpy(GetFiles().npy).ToFloat());
  }
  Report(state);
}

BENCHMARK(BM_ReadNpy)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadNpyToFloat)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadNpzStored)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadNpzDeflated)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseNpzStored)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseNpzDeflated)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
