#include "core/canonical.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace dsag::core {

UpAxisGuess DetectUpAxis(const Skeleton& skeleton, const Sequence& sequence) {
  UpAxisGuess guess;
  const int head = skeleton.Find("head");
  int left = skeleton.Find("left_foot"), right = skeleton.Find("right_foot");
  if (left < 0 || right < 0) left = skeleton.Find("left_ankle"), right = skeleton.Find("right_ankle");
  if (head < 0 || left < 0 || right < 0) return guess;
  const int J = skeleton.num_joints();
  // Per frame, head minus the feet's mean along x, y and z.
  std::array<std::vector<double>, 3> lead;
  for (const ActorMotion& a : sequence.actors) {
    if (a.joints.size() != static_cast<size_t>(sequence.num_frames) * J * 3) continue;
    for (int t = 0; t < sequence.num_frames; ++t) {
      if (!a.valid.empty() && !a.valid[t]) continue;
      const float* f = a.joints.data() + static_cast<size_t>(t) * J * 3;
      bool finite = true;
      double d[3];
      for (int k = 0; k < 3; ++k) {
        d[k] = f[head * 3 + k] - 0.5 * (f[left * 3 + k] + f[right * 3 + k]);
        finite = finite && std::isfinite(d[k]);
      }
      if (!finite) continue;
      for (int k = 0; k < 3; ++k) lead[k].push_back(d[k]);
    }
  }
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

}  // namespace dsag::core
