#include "core/canonical.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <vector>

#include "core/error.h"

namespace dsag::core {

namespace {

// Head minus the feet's mean at every finite frame of `f` (frames x J x 3,
// actor stride `stride` floats per frame), into lead.
void AddLeads(const float* f, int frames, size_t stride, int head, int left, int right,
              std::array<std::vector<double>, 3>* lead) {
  for (int t = 0; t < frames; ++t) {
    const float* p = f + static_cast<size_t>(t) * stride;
    bool finite = true;
    double d[3];
    for (int k = 0; k < 3; ++k) {
      d[k] = p[head * 3 + k] - 0.5 * (p[left * 3 + k] + p[right * 3 + k]);
      finite = finite && std::isfinite(d[k]);
    }
    if (!finite) continue;
    for (int k = 0; k < 3; ++k) (*lead)[k].push_back(d[k]);
  }
}

bool FootJoints(const Skeleton& skeleton, int* head, int* left, int* right) {
  *head = skeleton.Find("head");
  *left = skeleton.Find("left_foot"), *right = skeleton.Find("right_foot");
  if (*left < 0 || *right < 0) *left = skeleton.Find("left_ankle"), *right = skeleton.Find("right_ankle");
  return *head >= 0 && *left >= 0 && *right >= 0;
}

UpAxisGuess GuessFromLeads(std::array<std::vector<double>, 3>& lead) {
  UpAxisGuess guess;
  if (lead[0].empty()) return guess;
  double median[3];
  for (int k = 0; k < 3; ++k) {
    auto& v = lead[k];
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    median[k] = v[v.size() / 2];
  }
  guess.frames = static_cast<int>(lead[0].size());
  // Candidates: y and z, either sign (x is never up in the data we read).
  const std::array<std::pair<const char*, double>, 4> votes = {
      {{"y", median[1]}, {"-y", -median[1]}, {"z", median[2]}, {"-z", -median[2]}}};
  int best = 0;
  for (int i = 1; i < 4; ++i)
    if (votes[i].second > votes[best].second) best = i;
  double second = std::abs(median[0]);
  for (int i = 0; i < 4; ++i)
    if (i != best && i / 2 != best / 2) second = std::max(second, votes[i].second);
  guess.margin = votes[best].second - second;
  if (guess.margin >= 0.2) guess.axis = votes[best].first;
  return guess;
}

}  // namespace

UpAxisGuess DetectUpAxis(const Skeleton& skeleton, const Sequence& sequence) {
  int head = 0, left = 0, right = 0;
  if (!FootJoints(skeleton, &head, &left, &right)) return {};
  const int J = skeleton.num_joints();
  std::array<std::vector<double>, 3> lead;
  for (const ActorMotion& a : sequence.actors) {
    if (a.joints.size() != static_cast<size_t>(sequence.num_frames) * J * 3) continue;
    for (int t = 0; t < sequence.num_frames; ++t) {
      if (!a.valid.empty() && !a.valid[t]) continue;
      AddLeads(a.joints.data() + static_cast<size_t>(t) * J * 3, 1, 0, head, left, right, &lead);
    }
  }
  return GuessFromLeads(lead);
}

UpAxisGuess DetectUpAxis(const Skeleton& skeleton, const JointsView& v) {
  int head = 0, left = 0, right = 0;
  if (!FootJoints(skeleton, &head, &left, &right) || v.joints != skeleton.num_joints()) return {};
  std::array<std::vector<double>, 3> lead;
  const size_t stride = static_cast<size_t>(v.actors) * v.joints * 3;
  for (int a = 0; a < v.actors; ++a)
    AddLeads(v.data + static_cast<size_t>(a) * v.joints * 3, v.frames, stride, head, left, right, &lead);
  return GuessFromLeads(lead);
}

double PoseSpread(const JointsView& v) {
  std::vector<double> spreads;
  const int step = std::max(1, v.frames / 64);
  for (int t = 0; t < v.frames; t += step)
    for (int a = 0; a < v.actors; ++a) {
      const float* p = v.data + (static_cast<size_t>(t) * v.actors + a) * v.joints * 3;
      double mean[3] = {0, 0, 0};
      bool finite = true;
      for (int j = 0; j < v.joints; ++j)
        for (int k = 0; k < 3; ++k) {
          mean[k] += p[j * 3 + k] / v.joints;
          finite = finite && std::isfinite(p[j * 3 + k]);
        }
      if (!finite) continue;
      double far = 0;
      for (int j = 0; j < v.joints; ++j) {
        double d = 0;
        for (int k = 0; k < 3; ++k) d += (p[j * 3 + k] - mean[k]) * (p[j * 3 + k] - mean[k]);
        far = std::max(far, d);
      }
      if (far > 0) spreads.push_back(std::sqrt(far));
    }
  if (spreads.empty()) return 0;
  std::nth_element(spreads.begin(), spreads.begin() + spreads.size() / 2, spreads.end());
  return spreads[spreads.size() / 2];
}

double MetresPerUnitForSpread(double spread) {
  if (!(spread > 0) || !std::isfinite(spread)) return 0;
  if (spread <= 5) return 1.0;
  if (spread <= 250) return 0.01;
  if (spread <= 25000) return 0.001;
  return 0;
}

bool RotationToYUp(const std::string& axis, double* R) {
  // Rows of the turn about x for each up axis: R * up = +y.
  static const double kY[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  static const double kMinusY[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};  // 180 degrees
  static const double kZ[9] = {1, 0, 0, 0, 0, 1, 0, -1, 0};        // -90 degrees
  static const double kMinusZ[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};   // +90 degrees
  const double* r = axis == "y" ? kY : axis == "-y" ? kMinusY : axis == "z" ? kZ : axis == "-z" ? kMinusZ : nullptr;
  if (r == nullptr) return false;
  std::copy(r, r + 9, R);
  return true;
}

void Canonical::Apply(float* xyz, size_t points) const {
  if (IsIdentity()) return;
  const double* R = rotation;
  for (size_t i = 0; i < points; ++i) {
    float* p = xyz + i * 3;
    const double x = p[0], y = p[1], z = p[2];
    p[0] = static_cast<float>(scale * (R[0] * x + R[1] * y + R[2] * z));
    p[1] = static_cast<float>(scale * (R[3] * x + R[4] * y + R[5] * z));
    p[2] = static_cast<float>(scale * (R[6] * x + R[7] * y + R[8] * z));
  }
}

Canonical DecideCanonical(const Skeleton& skeleton, int64_t n,
                          const std::function<JointsView(int64_t, std::vector<float>*)>& sample,
                          const std::string& up, const std::string& units, const std::string& source) {
  static const std::map<std::string, double> kUnits = {{"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}};
  if (units != "auto" && !kUnits.count(units))
    throw UsageError("--units " + units + ": expected auto, m, cm or mm");
  double probe[9];
  if (up != "auto" && !RotationToYUp(up, probe)) throw UsageError("--up " + up + ": expected auto, y, -y, z or -z");
  Canonical c;
  c.units_how = units == "auto" ? "detected" : "given";
  c.up_how = up == "auto" ? "detected" : "given";
  // Up to 64 sequences, evenly spaced, measured once.
  std::vector<int64_t> picks;
  const int64_t take = std::min<int64_t>(n, 64);
  for (int64_t k = 0; k < take; ++k) picks.push_back(k * n / take);
  std::vector<std::vector<float>> joints;
  std::vector<JointsView> views;
  for (int64_t i : picks) {
    std::vector<float> buffer;
    const JointsView v = sample(i, &buffer);
    std::vector<float> own(v.data, v.data + static_cast<size_t>(v.frames) * v.actors * v.joints * 3);
    joints.push_back(std::move(own));
    views.push_back({nullptr, v.frames, v.actors, v.joints});
  }
  for (size_t k = 0; k < views.size(); ++k) views[k].data = joints[k].data();
  if (units == "auto") {
    std::vector<double> spreads;
    for (const JointsView& v : views)
      if (const double s = PoseSpread(v); s > 0) spreads.push_back(s);
    if (spreads.empty()) throw InputError(source, "joints", "no finite pose to measure the units of; give --units");
    std::nth_element(spreads.begin(), spreads.begin() + spreads.size() / 2, spreads.end());
    c.spread = spreads[spreads.size() / 2];
    c.scale = MetresPerUnitForSpread(c.spread);
    if (c.scale == 0)
      throw InputError(source, "joints",
                       fmt::format("a median pose spread of {:.4g} is neither metres, centimetres nor "
                                   "millimetres; give --units m|cm|mm",
                                   c.spread));
    c.units = c.scale == 1.0 ? "m" : c.scale == 0.01 ? "cm" : "mm";
  } else {
    c.units = units;
    c.scale = kUnits.at(units);
  }
  if (up == "auto") {
    std::map<std::string, int> votes;
    for (JointsView v : views) {
      std::vector<float> metres(v.data, v.data + static_cast<size_t>(v.frames) * v.actors * v.joints * 3);
      for (float& x : metres) x = static_cast<float>(x * c.scale);
      v.data = metres.data();
      const UpAxisGuess g = DetectUpAxis(skeleton, v);
      if (!g.axis.empty()) ++votes[g.axis];
    }
    std::string best;
    int most = 0;
    for (const auto& [axis, k] : votes)
      if (k > most) best = axis, most = k;
    if (best.empty()) {
      c.up = "y";
      c.up_how = "assumed";
    } else {
      c.up = best;
    }
  } else {
    c.up = up;
  }
  RotationToYUp(c.up, c.rotation);
  return c;
}

}  // namespace dsag::core
