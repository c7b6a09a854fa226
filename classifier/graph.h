// The skeleton graph CTR-GCN convolves over, built from any skeleton's
// parents the way CTR-GCN's graph/tools.py builds NTU's: three subsets,
// identity, inward (child -> parent) and outward (parent -> child), each
// directed adjacency column-normalised (A · D⁻¹, D the column sums).
#pragma once

#include <vector>

namespace dsag::classifier {

// (3, V, V) row-major: [subset][row][col]. With an edge (i, j) meaning
// "i -> j", A[j][i] = 1 (tools.edge2mat), then each column divided by its sum
// (tools.normalize_digraph; all-zero columns stay zero).
std::vector<float> SpatialGraph(const std::vector<int>& parents);

}  // namespace dsag::classifier
