// Classifier forward (eval, features) and training-step throughput in
// sequences/s, for one architecture on one skeleton; prints one JSON line.
// bench/classifier_vs_pytorch.sh runs it beside the PyTorch restatement
// (tests/classifier/ctrgcn_reference.py) with the same threads and batch.
//
//   classifier_bench --arch ctrgcn-lite --topology smplh52 --batch 16 --threads 2 [--train]
#include <malloc.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <torch/csrc/autograd/profiler_legacy.h>

#include "classifier/checkpoint.h"
#include "classifier/ctrgcn.h"
#include "classifier/graph.h"
#include "core/skeleton.h"
#include "model/torch_runtime.h"

int main(int argc, char** argv) {
  std::string arch = "ctrgcn-lite", topology = "smplh52";
  int batch = 16, threads = 2, classes = 120;
  double seconds = 5;
  bool train = false;
  std::string profile;
  std::string channels, strides;  // "16,16,32": another shape than the arch's
  int window = 0;  // a chrome trace of one step, for finding the slow op
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&] { return std::string(i + 1 < argc ? argv[++i] : ""); };
    if (a == "--arch") arch = next();
    else if (a == "--topology") topology = next();
    else if (a == "--batch") batch = std::atoi(next().c_str());
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--classes") classes = std::atoi(next().c_str());
    else if (a == "--seconds") seconds = std::atof(next().c_str());
    else if (a == "--train") train = true;
    else if (a == "--profile") profile = next();
    else if (a == "--channels") channels = next();
    else if (a == "--strides") strides = next();
    else if (a == "--window") window = std::atoi(next().c_str());
    else if (a == "--reference-order") dsag::classifier::SetFastEval(false);
  }
  mallopt(M_MMAP_THRESHOLD, 1 << 30);  // as dsag-torch does (cli/main.cc)
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  dsag::model::SetTorchThreads(threads);  // as dsag-torch sets them (OpenBLAS single-threaded)
  torch::manual_seed(0);
  const dsag::core::Skeleton s = dsag::core::SkeletonFromId(topology);
  dsag::classifier::ArchSpec spec = dsag::classifier::SpecFromName(arch);
  const auto ints = [](const std::string& text) {
    std::vector<int> v;
    for (size_t p = 0; p < text.size();) {
      const size_t q = text.find(',', p);
      v.push_back(std::atoi(text.substr(p, q - p).c_str()));
      p = q == std::string::npos ? text.size() : q + 1;
    }
    return v;
  };
  if (!channels.empty()) spec.channels = ints(channels);
  if (!strides.empty()) spec.strides = ints(strides);
  if (window > 0) spec.window = window;
  dsag::classifier::ClassifierInfo info;
  info.spec = spec;
  info.skeleton = s;
  info.class_names.assign(classes, "");
  const dsag::classifier::Network model = dsag::classifier::MakeNetwork(info);
  const torch::Tensor x = torch::randn({batch, 3, spec.window, s.num_joints(), spec.num_person});
  const torch::Tensor y = torch::randint(0, classes, {batch}, torch::kInt64);
  torch::optim::SGD opt(model->parameters(), torch::optim::SGDOptions(0.01).momentum(0.9).nesterov(true));
  double phase[3] = {0, 0, 0};  // forward, backward, optimiser step (train)
  const auto step = [&] {
    if (train) {
      model->train();
      const auto t0 = std::chrono::steady_clock::now();
      opt.zero_grad();
      torch::Tensor loss = torch::nn::functional::cross_entropy(model->Forward(x).logits, y);
      const auto t1 = std::chrono::steady_clock::now();
      loss.backward();
      const auto t2 = std::chrono::steady_clock::now();
      opt.step();
      const auto t3 = std::chrono::steady_clock::now();
      phase[0] += std::chrono::duration<double>(t1 - t0).count();
      phase[1] += std::chrono::duration<double>(t2 - t1).count();
      phase[2] += std::chrono::duration<double>(t3 - t2).count();
    } else {
      torch::InferenceMode guard;
      model->eval();
      model->Forward(x);
    }
  };
  for (int w = 0; w < 5; ++w) step();  // warm-up: oneDNN creates its primitives in the first calls
  if (!profile.empty()) {
    torch::autograd::profiler::RecordProfile guard(profile);
    step();
  }
  int64_t n = 0;
  phase[0] = phase[1] = phase[2] = 0;
  const auto t0 = std::chrono::steady_clock::now();
  double dt = 0;
  while (dt < seconds) {
    step();
    n += batch;
    dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  std::printf("{\"impl\": \"dsag\", \"arch\": \"%s\", \"topology\": \"%s\", \"mode\": \"%s\", \"batch\": %d, "
              "\"threads\": %d, \"sequences_per_s\": %.2f",
              arch.c_str(), topology.c_str(), train ? "train" : "features", batch, threads, n / dt);
  if (train) {
    const double steps = static_cast<double>(n / batch);
    std::printf(", \"ms_forward\": %.2f, \"ms_backward\": %.2f, \"ms_step\": %.2f", 1e3 * phase[0] / steps,
                1e3 * phase[1] / steps, 1e3 * phase[2] / steps);
  }
  std::printf("}\n");
  return 0;
}
