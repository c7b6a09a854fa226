#include "classifier/graph.h"

#include <cstddef>

namespace dsag::classifier {
namespace {

void NormalizeColumns(float* a, int v) {
  for (int col = 0; col < v; ++col) {
    double sum = 0;
    for (int row = 0; row < v; ++row) sum += a[row * v + col];
    if (sum > 0)
      for (int row = 0; row < v; ++row) a[row * v + col] = static_cast<float>(a[row * v + col] / sum);
  }
}

}  // namespace

std::vector<float> SpatialGraph(const std::vector<int>& parents) {
  const int v = static_cast<int>(parents.size());
  std::vector<float> a(static_cast<size_t>(3) * v * v, 0.0f);
  float* identity = a.data();
  float* inward = a.data() + static_cast<size_t>(v) * v;
  float* outward = a.data() + static_cast<size_t>(2) * v * v;
  for (int j = 0; j < v; ++j) {
    identity[j * v + j] = 1.0f;
    const int p = parents[j];
    if (p < 0) continue;
    inward[p * v + j] = 1.0f;   // edge j -> p: A[p][j]
    outward[j * v + p] = 1.0f;  // edge p -> j: A[j][p]
  }
  NormalizeColumns(inward, v);
  NormalizeColumns(outward, v);
  return a;
}

}  // namespace dsag::classifier
