// DSAG generator throughput: training steps (forward, loss with FK,
// backward, Adam) and sampling (prior + decoder) in sequences/s on random
// inputs of the config's shape, plus peak RSS; prints one JSON line.
// bench/dsag_train_vs_pytorch.sh runs it beside the PyTorch restatement
// (tests/model/dsag_reference.py) with the same threads and batch.
//
//   dsag_train_bench --config ntu_xpose --classes 120 --batch 100 --threads 2 --seconds 30 [--set key=value ...]
#include <malloc.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/skeleton.h"
#include "formats/config.h"
#include "model/builtin_configs.h"
#include "model/dsag_data.h"
#include "model/dsag_net.h"
#include "model/torch_runtime.h"

int main(int argc, char** argv) {
  std::string config_name = "ntu_xpose";
  int batch = 100, threads = 2, classes = 120;
  double seconds = 30;
  std::vector<std::string> sets;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&] { return std::string(i + 1 < argc ? argv[++i] : ""); };
    if (a == "--config") config_name = next();
    else if (a == "--batch") batch = std::atoi(next().c_str());
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--classes") classes = std::atoi(next().c_str());
    else if (a == "--seconds") seconds = std::atof(next().c_str());
    else if (a == "--set") sets.push_back(next());
  }
  mallopt(M_MMAP_THRESHOLD, 1 << 30);  // as dsag-torch does (cli/main.cc)
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  dsag::model::SetTorchThreads(threads);  // as dsag-torch sets them (OpenBLAS single-threaded)
  torch::manual_seed(0);
  using namespace dsag;
  model::DsagConfig c;
  formats::ConfigBinder b;
  c.Bind(&b);
  std::string source;
  b.LoadString(model::GeneratorConfigText(config_name, &source), source);
  for (const std::string& one : sets) b.Set(one, "--set");
  const core::Skeleton sk = core::MakeSkeleton(core::Topology::kSmplh52);
  const model::StreamLayout l = model::LayoutFor(sk, c);
  const model::DsagShape s =
      model::ShapeFor(c, static_cast<int>(l.body.size()), static_cast<int>(l.hand.size()), classes);
  model::DsagNet net(c, s);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(c.learning_rate).weight_decay(c.weight_decay));
  const int64_t B = batch, T = s.frames, P = s.actors, J = sk.num_joints();
  model::DsagInput in;
  in.body = torch::randn({B, T, P * s.body_joints * 6});
  in.hand = torch::randn({B, T, P * s.hand_joints * 6});
  in.label = torch::zeros({B, classes});
  for (int64_t k = 0; k < B; ++k) in.label[k][k % classes] = 1;
  in.viewpoint = torch::randn({B, 6});
  in.root = torch::randn({B, T, 3 * P});
  in.duration = torch::rand({B, T, 1});
  in.wrist = torch::randn({B, T, 6 * P});
  model::DsagTarget t;
  t.offsets = torch::randn({B, P, J, 3}) * 0.1;
  t.mask = torch::ones({B, T});
  t.leg = torch::zeros({B});
  t.joints = torch::randn({B, T, P, J, 3});
  const auto step = [&] {
    opt.zero_grad();
    const model::DsagOutput o = net->Forward(in);
    const model::DsagLoss loss = model::ComputeLoss(c, in, o, t, sk.parents, l.body, l.hand, l.legs);
    loss.total.backward();
    opt.step();
  };
  using Clock = std::chrono::steady_clock;
  net->train();
  step();  // warm-up
  int steps = 0;
  const auto t0 = Clock::now();
  double elapsed = 0;
  while (elapsed < seconds || steps < 2) {
    step();
    ++steps;
    elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  const double train_rate = steps * B / elapsed;
  net->eval();
  int decodes = 0;
  const auto t1 = Clock::now();
  double e2 = 0;
  {
    torch::NoGradGuard g;
    while (e2 < seconds / 3 || decodes < 2) {
      const torch::Tensor z = net->SamplePrior(torch::arange(B, torch::kInt64).remainder(classes));
      const model::DsagOutput o = net->Decode(z, in.label, in.viewpoint);
      model::JointsFromRotations(model::StreamsToSkeleton(o.body, o.hand, l.body, l.hand), t.offsets, sk.parents);
      ++decodes;
      e2 = std::chrono::duration<double>(Clock::now() - t1).count();
    }
  }
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  std::printf("{\"impl\": \"dsag\", \"config\": \"%s\", \"batch\": %d, \"threads\": %d, \"parameters\": %lld, "
              "\"train_samples_per_s\": %.3f, \"generate_sequences_per_s\": %.3f, \"peak_rss_mb\": %.1f}\n",
              config_name.c_str(), batch, threads, static_cast<long long>(net->NumParameters()), train_rate,
              decodes * B / e2, ru.ru_maxrss / 1024.0);
  return 0;
}
