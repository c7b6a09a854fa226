#include "prep/assignment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/error.h"

namespace dsag::prep {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void CheckShape(int rows, int cols, const std::vector<double>& cost) {
  if (rows < 0 || cols < 0)
    throw core::UsageError("SolveAssignment: negative size " + std::to_string(rows) + " x " +
                           std::to_string(cols));
  if (cost.size() != static_cast<size_t>(rows) * static_cast<size_t>(cols))
    throw core::UsageError("SolveAssignment: cost has " + std::to_string(cost.size()) +
                           " values, expected " + std::to_string(rows) + " x " +
                           std::to_string(cols));
}

}  // namespace

std::vector<int> SolveAssignment(int rows, int cols, const std::vector<double>& cost, double gate) {
  CheckShape(rows, cols, cost);
  if (std::isnan(gate)) throw core::UsageError("SolveAssignment: gate is NaN");
  std::vector<int> result(rows, -1);
  if (rows == 0 || cols == 0) return result;
  if (rows > cols) {
    // Both objectives are symmetric in rows and columns (up to a constant),
    // so solve the transpose: fewer augmentations, and ties still go to the
    // lower indices of both.
    std::vector<double> transposed(cost.size());
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        transposed[static_cast<size_t>(c) * rows + r] = cost[static_cast<size_t>(r) * cols + c];
    const std::vector<int> by_col = SolveAssignment(cols, rows, transposed, gate);
    for (int c = 0; c < cols; ++c)
      if (by_col[c] >= 0) result[by_col[c]] = c;
    return result;
  }

  auto allowed = [&](double c) { return !std::isnan(c) && c < gate && c < kInf; };
  // The price of leaving a row unmatched. With an infinite gate it must
  // exceed any gain from a cheaper matching with one pair fewer:
  // cmax + k (cmax - cmin) for every k <= min(rows, cols).
  double unmatched = gate;
  if (!(gate < kInf)) {
    double lo = kInf, hi = -kInf;
    for (double c : cost) {
      if (!allowed(c)) continue;
      lo = std::min(lo, c);
      hi = std::max(hi, c);
    }
    if (!(lo < kInf)) return result;  // Nothing allowed.
    unmatched = hi + (std::min(rows, cols) + 1.0) * (hi - lo) + 1.0;
  }

  // Columns 1..cols are real, cols + r (r = 1..rows) is row r's own
  // "unmatched" column, so a complete matching of the rows always exists and
  // every augmenting search ends at a finite reduced cost.
  const int n = rows;
  const int m = cols + rows;
  auto a = [&](int i, int j) -> double {  // 1-based.
    if (j <= cols) {
      const double c = cost[static_cast<size_t>(i - 1) * cols + (j - 1)];
      return allowed(c) ? c : kInf;
    }
    return j - cols == i ? unmatched : kInf;
  };
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0), minv(m + 1);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  std::vector<char> used(m + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0, j) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        // Strict: the lowest column index wins a tie.
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      // Unreachable: row i0's own column is always a finite way out.
      if (j1 == 0) throw std::logic_error("SolveAssignment: no augmenting path");
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= cols; ++j)
    if (p[j] != 0) result[p[j] - 1] = j - 1;
  return result;
}

double AssignmentObjective(int rows, int cols, const std::vector<double>& cost, double gate,
                           const std::vector<int>& assignment) {
  CheckShape(rows, cols, cost);
  if (assignment.size() != static_cast<size_t>(rows))
    throw core::UsageError("AssignmentObjective: assignment has " +
                           std::to_string(assignment.size()) + " rows, expected " +
                           std::to_string(rows));
  double total = 0.0;
  for (int r = 0; r < rows; ++r) {
    const int c = assignment[r];
    if (c < 0) {
      total += gate;
    } else {
      if (c >= cols) throw core::UsageError("AssignmentObjective: column out of range");
      total += cost[static_cast<size_t>(r) * cols + c];
    }
  }
  return total;
}

}  // namespace dsag::prep
