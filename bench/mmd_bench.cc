// MMD-A + MMD-S over all 14 bandwidths (metrics/mmd.h).
//
//   mmd_bench [--benchmark_filter=...]        Google Benchmark runs:
//     300 vs 300 sequences of 64 x 52 x 3, both variants (the < 1 s target), and
//     3000 vs 3000 once, reporting peak RSS (the bounded-memory target).
//   mmd_bench --files REAL.npy GENERATED.npy [dsag|sagcn]
//     times one run on two .npy files and prints {"seconds", "cpu_seconds",
//     "mmd_a", "mmd_s", "curve_a", "curve_s", "peak_rss_MiB"} as JSON; bench/mmd_vs_numpy.py uses
//     it to put the NumPy reference formulation side by side on the same data.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <chrono>
#include <cstring>
#include <ctime>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>

#include "metrics/arrays.h"
#include "metrics/mmd.h"

namespace {

using dsag::metrics::MmdOptions;
using dsag::metrics::MmdVariant;
using dsag::metrics::RowMatrix;

constexpr int64_t kFrames = 64;
constexpr int64_t kValuesPerFrame = 52 * 3;

// Joint-like values: a per-sequence offset plus per-frame noise, in metres.
RowMatrix MakeSet(int64_t n, uint32_t seed, double shift) {
  std::mt19937 engine(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  RowMatrix m(n, kFrames * kValuesPerFrame);
  for (int64_t i = 0; i < n; ++i) {
    const double offset = 0.2 * normal(engine) + shift;
    for (int64_t k = 0; k < m.cols(); ++k) m(i, k) = offset + 0.1 * normal(engine);
  }
  return m;
}

double PeakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux reports KiB.
}

void BM_Mmd(benchmark::State& state) {
  const int64_t n = state.range(0);
  MmdOptions options;
  options.variant = state.range(1) == 0 ? MmdVariant::kDsag : MmdVariant::kSagcn;
  const RowMatrix x = MakeSet(n, 1, 0.0);
  const RowMatrix y = MakeSet(n, 2, 0.05);
  dsag::metrics::MmdResult result;
  for (auto _ : state) {
    result = dsag::metrics::ComputeMmd({x, kFrames}, {y, kFrames}, {}, {}, options);
    // The whole struct: DoNotOptimize on a lone double misbehaved with this
    // benchmark version and GCC (the counter below read garbage).
    benchmark::DoNotOptimize(result);
  }
  state.counters["mmd_a"] = result.mmd_a;
  state.counters["mmd_s"] = result.mmd_s;
  state.counters["peak_rss_MiB"] = PeakRssMiB();
  state.SetLabel(dsag::metrics::MmdVariantName(options.variant));
}
BENCHMARK(BM_Mmd)
    ->Args({300, 0})
    ->Args({300, 1})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
// Runs last so that the 300-sequence runs' peak RSS is not inflated by it.
BENCHMARK(BM_Mmd)
    ->Args({3000, 0})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

int RunOnFiles(const char* real_path, const char* generated_path, const char* variant) {
  const auto real = dsag::metrics::LoadMotionArray(real_path);
  const auto generated = dsag::metrics::LoadMotionArray(generated_path);
  dsag::metrics::CheckSameLayout(real, generated);
  MmdOptions options;
  if (variant) options.variant = dsag::metrics::ParseMmdVariant(variant);
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  const auto result = dsag::metrics::ComputeMmd(real.View(), generated.View(), {}, {}, options);
  const double cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  nlohmann::ordered_json out;
  out["seconds"] = seconds;
  out["cpu_seconds"] = cpu_seconds;  // All threads together.
  out["variant"] = dsag::metrics::MmdVariantName(options.variant);
  out["mmd_a"] = result.mmd_a;
  out["mmd_s"] = result.mmd_s;
  out["curve_a"] = result.pooled_curves.a;
  out["curve_s"] = result.pooled_curves.s;
  out["peak_rss_MiB"] = PeakRssMiB();
  std::cout << out.dump() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 4 && std::strcmp(argv[1], "--files") == 0) {
    try {
      return RunOnFiles(argv[2], argv[3], argc >= 5 ? argv[4] : nullptr);
    } catch (const std::exception& e) {
      std::cerr << "error: " << e.what() << "\n";
      return 1;
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
