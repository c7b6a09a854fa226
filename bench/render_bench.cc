// Frames per second of the skeleton renderer at 640x480 for a two-actor
// smplh52 sequence (the target: >= 200 frames/s on one core).
// Run: ./build/bench/render_bench
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>

#include "core/kinematics.h"
#include "core/rest_template.h"
#include "core/rotation.h"
#include "render/renderer.h"

namespace {

using dsag::core::Sequence;

// Two actors waving their arms and curling their fingers, walking apart.
Sequence MakeSequence(const dsag::core::Skeleton& s, int frames) {
  const int J = s.num_joints();
  const auto offsets_d = dsag::core::RestOffsets(s);
  std::vector<float> offsets(offsets_d.begin(), offsets_d.end());
  Sequence q;
  q.name = "S001C001P001R001A050";
  q.num_frames = frames;
  for (int p = 0; p < 2; ++p) {
    dsag::core::ActorMotion a;
    std::vector<float> sixd(static_cast<size_t>(frames) * J * 6), root(frames * 3);
    for (int t = 0; t < frames; ++t) {
      for (int j = 0; j < J; ++j) {
        const double phase = 0.15 * t + 0.3 * j + p;
        Eigen::Vector3d aa(0.3 * std::sin(phase), 0.2 * std::cos(phase),
                           0.25 * std::sin(2 * phase));
        if (j >= 22) aa = Eigen::Vector3d(0, 0, 0.6 * (1 + std::sin(phase)));
        const auto d = dsag::core::RotationMatrixToSixd(dsag::core::AngleAxisToRotationMatrix(aa));
        for (int k = 0; k < 6; ++k) sixd[(static_cast<size_t>(t) * J + j) * 6 + k] = d[k];
      }
      root[3 * t] = (p == 0 ? -0.6f : 0.6f) + 0.004f * t * (p == 0 ? -1 : 1);
      root[3 * t + 1] = 0.95f;
      root[3 * t + 2] = 0;
    }
    a.joints.resize(static_cast<size_t>(frames) * J * 3);
    dsag::core::ForwardKinematicsSixd(s.parents, frames, sixd.data(), offsets.data(), root.data(),
                                      a.joints.data());
    a.rotations_6d = sixd;
    a.root = root;
    a.valid.assign(frames, 1);
    a.rest_offsets = offsets;
    q.actors.push_back(std::move(a));
  }
  return q;
}

void BM_RenderTwoActors(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto s = dsag::core::MakeSkeleton(dsag::core::Topology::kSmplh52);
  const auto q = MakeSequence(s, 120);
  dsag::render::RenderOptions options;
  options.antialias = state.range(0) != 0;
  dsag::render::SequenceRenderer renderer(s, q, options, "A050 two actors");
  cv::Mat image;
  int t = 0;
  for (auto _ : state) {
    renderer.RenderFrame(t, &image);
    benchmark::DoNotOptimize(image.data);
    t = (t + 1) % q.num_frames;
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderTwoActors)->Arg(1)->Arg(0)->ArgName("antialias")->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
