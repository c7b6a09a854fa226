// Cost of `dsag metrics score` at the paper's scale, part by part, on
// synthetic prepared sides (metrics/score.h): 104 classes, 300 generated per
// class (31,200) against a real split of about 16,000, T = 64, two actors of
// 52 joints (312 values per frame), 64-d (ctrgcn-lite) or 256-d (ctrgcn)
// features. Prints one JSON object.
//
//   score_bench [--classes 104] [--real-per-class 154] [--gen-per-class 300]
//               [--features 64] [--repeats 20] [--mmd-n 250,500,1000]
//
// FID + accuracy and diversity/multimodality are timed at full scale for all
// replications; the pooled MMD of one replication is timed at the --mmd-n pair
// counts and extrapolated with the fitted power of N (it is O(N^2)).
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "metrics/mmd.h"
#include "metrics/score.h"

using namespace dsag::metrics;

namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double PeakRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

ScoreSide MakeSide(const std::string& name, int classes, int per_class, int64_t T, int64_t D,
                   int F, uint32_t seed) {
  ScoreSide s;
  s.name = name;
  s.frames = T;
  s.dim = D;
  s.feature_dim = F;
  s.num_logits = classes;
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  s.n = static_cast<int64_t>(classes) * per_class;
  s.joints.resize(static_cast<size_t>(s.n * T * D));
  for (float& v : s.joints) v = 0.3f * g(rng);
  for (int c = 0; c < classes; ++c)
    for (int k = 0; k < per_class; ++k) {
      s.classes.push_back(c);
      s.target.push_back(c);
      for (int f = 0; f < F; ++f) s.features.push_back(g(rng) + 0.05f * (c % 7) * (f % 3));
      for (int l = 0; l < classes; ++l) s.logits.push_back(l == c ? 1.0f : g(rng));
    }
  return s;
}

std::vector<int> ParseList(const std::string& text) {
  std::vector<int> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(std::atoi(item.c_str()));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int classes = 104, real_per_class = 154, gen_per_class = 300, features = 64, repeats = 20;
  int threads = 2;
  std::vector<int> mmd_n = {250, 500, 1000};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--classes") classes = std::atoi(v.c_str());
    else if (a == "--real-per-class") real_per_class = std::atoi(v.c_str());
    else if (a == "--gen-per-class") gen_per_class = std::atoi(v.c_str());
    else if (a == "--features") features = std::atoi(v.c_str());
    else if (a == "--repeats") repeats = std::atoi(v.c_str());
    else if (a == "--threads") threads = std::atoi(v.c_str());
    else if (a == "--mmd-n") mmd_n = ParseList(v);
  }
  tbb::global_control control(tbb::global_control::max_allowed_parallelism, threads);
  const int64_t T = 64, D = 312;
  nlohmann::ordered_json out;
  out["classes"] = classes;
  out["real"] = classes * real_per_class;
  out["generated"] = classes * gen_per_class;
  out["frames"] = T;
  out["values_per_frame"] = D;
  out["features"] = features;
  out["repeats"] = repeats;
  out["threads"] = threads;

  // Everything but the pooled MMD at full scale: Score() on sides whose
  // joints are 1 frame of 3 values (so its MMD costs nothing and is measured
  // apart below), with full-size features and logits.
  double t0 = Now();
  const ScoreSide real_small = MakeSide("real", classes, real_per_class, 1, 3, features, 1);
  const ScoreSide gen_small = MakeSide("generated", classes, gen_per_class, 1, 3, features, 2);
  out["make_sides_s"] = Now() - t0;
  std::vector<std::string> names(classes);
  for (int c = 0; c < classes; ++c) names[c] = "class " + std::to_string(c);
  ScoreOptions o;
  o.ApplyPreset(gen_per_class);
  o.repeats = repeats;
  t0 = Now();
  const ScoreResult r = Score(real_small, gen_small, names, o);
  out["score_without_mmd_s"] = Now() - t0 - r.seconds_mmd;
  out["fid_accuracy_s"] = r.seconds_fid;
  out["diversity_s"] = r.seconds_diversity;
  out["mmd_computations_whole_set"] = r.mmd_computations;

  // One replication's pooled MMD (dsag variant) at growing pair counts.
  nlohmann::ordered_json mmd = nlohmann::ordered_json::array();
  std::vector<double> ln_n, ln_t;
  for (int n : mmd_n) {
    RowMatrix x(n, T * D), y(n, T * D);
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0.0, 0.3);
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = g(rng), y.data()[i] = g(rng) + 0.01;
    MmdOptions m;
    t0 = Now();
    const MmdResult res = ComputeMmd({x, T}, {y, T}, {}, {}, m);
    const double t = Now() - t0;
    mmd.push_back({{"pairs", n}, {"seconds", t}, {"mmd_a", res.mmd_a}});
    ln_n.push_back(std::log(n));
    ln_t.push_back(std::log(t));
  }
  out["mmd_one_replication"] = mmd;
  // Least-squares slope of log t against log n.
  double mx = 0, my = 0;
  for (size_t i = 0; i < ln_n.size(); ++i) mx += ln_n[i], my += ln_t[i];
  mx /= ln_n.size(), my /= ln_t.size();
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < ln_n.size(); ++i)
    sxy += (ln_n[i] - mx) * (ln_t[i] - my), sxx += (ln_n[i] - mx) * (ln_n[i] - mx);
  const double power = sxx > 0 ? sxy / sxx : 2.0;
  const int64_t pairs = static_cast<int64_t>(classes) * std::min(real_per_class, gen_per_class);
  const double per_rep = std::exp(ln_t.back() + power * (std::log(pairs) - ln_n.back()));
  out["mmd_fitted_power_of_n"] = power;
  out["mmd_pairs_at_scale"] = pairs;
  out["mmd_one_replication_at_scale_s"] = per_rep;
  out["peak_rss_mib"] = PeakRssMiB();
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}
