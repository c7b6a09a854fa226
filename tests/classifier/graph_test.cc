#include "classifier/graph.h"

#include <gtest/gtest.h>

#include "core/skeleton.h"

namespace dsag::classifier {
namespace {

float At(const std::vector<float>& a, int v, int k, int row, int col) {
  return a[(static_cast<size_t>(k) * v + row) * v + col];
}

TEST(SpatialGraphTest, ThreeSubsetsColumnNormalisedAsCtrGcnBuildsThem) {
  // 0 <- 1, 0 <- 2, 2 <- 3: joint 0 has two children.
  const std::vector<int> parents = {-1, 0, 0, 2};
  const std::vector<float> a = SpatialGraph(parents);
  ASSERT_EQ(a.size(), 3u * 4 * 4);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_EQ(At(a, 4, 0, i, j), i == j ? 1.0f : 0.0f);
  // Inward (child -> parent): A[parent][child], one entry per column -> 1.
  EXPECT_FLOAT_EQ(At(a, 4, 1, 0, 1), 1.0f);
  EXPECT_FLOAT_EQ(At(a, 4, 1, 0, 2), 1.0f);
  EXPECT_FLOAT_EQ(At(a, 4, 1, 2, 3), 1.0f);
  EXPECT_FLOAT_EQ(At(a, 4, 1, 1, 0), 0.0f);
  // Outward (parent -> child): A[child][parent], column 0 holds two -> 1/2.
  EXPECT_FLOAT_EQ(At(a, 4, 2, 1, 0), 0.5f);
  EXPECT_FLOAT_EQ(At(a, 4, 2, 2, 0), 0.5f);
  EXPECT_FLOAT_EQ(At(a, 4, 2, 3, 2), 1.0f);
  EXPECT_FLOAT_EQ(At(a, 4, 2, 0, 1), 0.0f);
}

TEST(SpatialGraphTest, EveryNonEmptyColumnSumsToOneOnEveryTopology) {
  for (const char* id : {"smplh52", "smplx55", "smpl24", "ntu25"}) {
    const core::Skeleton s = core::SkeletonFromId(id);
    const int v = s.num_joints();
    const std::vector<float> a = SpatialGraph(s.parents);
    for (int k = 1; k < 3; ++k)
      for (int col = 0; col < v; ++col) {
        double sum = 0;
        for (int row = 0; row < v; ++row) sum += At(a, v, k, row, col);
        EXPECT_TRUE(sum == 0.0 || std::abs(sum - 1.0) < 1e-6) << id << " subset " << k << " col " << col;
      }
  }
}

}  // namespace
}  // namespace dsag::classifier
