// Optimal assignment with forbidden pairs (the Hungarian method in the
// shortest-augmenting-path form of Jonker and Volgenant, O(n^3)), used to
// match a frame's detections to the live tracks.
#pragma once

#include <vector>

namespace dsag::prep {

// Matches rows to columns of a rows x cols cost matrix (row-major,
// cost[r * cols + c]); each row gets at most one column and each column at
// most one row. A pair whose cost is >= gate, +inf or NaN is forbidden.
//
// Objective: with a finite gate, leaving a row unmatched costs `gate`, so the
// result minimises sum(matched costs) + gate * (unmatched rows), i.e. a pair
// is taken when it saves (gate - cost) overall. With gate = +inf the result
// has the largest possible number of matched pairs and, among those, the
// smallest total cost.
//
// Returns, for each row, its column or -1. Deterministic: the shorter side is
// augmented in index order and, among candidates of equal reduced cost, the
// lowest index wins, so equal inputs give equal outputs; with all costs
// equal, row r gets column r (r < min(rows, cols)). Costs must be far below
// 1e300 in magnitude. Throws UsageError
// when rows or cols is negative, cost.size() != rows * cols or gate is NaN.
std::vector<int> SolveAssignment(int rows, int cols, const std::vector<double>& cost, double gate);

// sum(matched costs) + gate * (unmatched rows) of an assignment, the
// objective above for a finite gate (for checking a result).
double AssignmentObjective(int rows, int cols, const std::vector<double>& cost, double gate,
                           const std::vector<int>& assignment);

}  // namespace dsag::prep
