// The assignment solver against exhaustive search on small random matrices,
// both objectives (finite and infinite gate), forbidden pairs and ties.
#include "prep/assignment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <vector>

#include "core/error.h"

namespace dsag::prep {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Best (matched pairs, objective) by trying every partial injective map.
struct Best {
  int matched = -1;
  double objective = kInf;  // Finite gate: sum + gate * unmatched; infinite: sum.
};

void Search(int r, int rows, int cols, const std::vector<double>& cost, double gate,
            std::vector<char>* used, int matched, double sum, Best* best) {
  if (r == rows) {
    if (std::isfinite(gate)) {
      const double obj = sum + gate * (rows - matched);
      if (obj < best->objective) *best = {matched, obj};
    } else if (matched > best->matched || (matched == best->matched && sum < best->objective)) {
      *best = {matched, sum};
    }
    return;
  }
  Search(r + 1, rows, cols, cost, gate, used, matched, sum, best);  // Row r unmatched.
  for (int c = 0; c < cols; ++c) {
    const double x = cost[r * cols + c];
    if ((*used)[c] || std::isnan(x) || !(x < gate) || !(x < kInf)) continue;
    (*used)[c] = 1;
    Search(r + 1, rows, cols, cost, gate, used, matched + 1, sum + x, best);
    (*used)[c] = 0;
  }
}

Best BruteForce(int rows, int cols, const std::vector<double>& cost, double gate) {
  Best best;
  std::vector<char> used(cols, 0);
  Search(0, rows, cols, cost, gate, &used, 0, 0.0, &best);
  return best;
}

// Checks that `a` is a valid assignment using only allowed pairs; returns
// (matched, sum of matched costs).
std::pair<int, double> Evaluate(int rows, int cols, const std::vector<double>& cost, double gate,
                                const std::vector<int>& a) {
  EXPECT_EQ(a.size(), static_cast<size_t>(rows));
  std::set<int> cols_used;
  int matched = 0;
  double sum = 0.0;
  for (int r = 0; r < rows; ++r) {
    if (a[r] < 0) {
      EXPECT_EQ(a[r], -1);
      continue;
    }
    EXPECT_LT(a[r], cols);
    EXPECT_TRUE(cols_used.insert(a[r]).second) << "column " << a[r] << " used twice";
    const double x = cost[r * cols + a[r]];
    EXPECT_TRUE(x < gate && std::isfinite(x)) << "forbidden pair " << r << "," << a[r];
    ++matched;
    sum += x;
  }
  return {matched, sum};
}

std::vector<double> RandomCost(std::mt19937* rng, int rows, int cols, double forbid_p,
                               bool integers) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> cost(rows * cols);
  for (double& x : cost) {
    if (u(*rng) < forbid_p) {
      x = u(*rng) < 0.5 ? kInf : std::numeric_limits<double>::quiet_NaN();
    } else {
      // Integers make exact ties common; reals exercise the general case.
      x = integers ? std::floor(u(*rng) * 4.0) : u(*rng) * 10.0 - 2.0;
    }
  }
  return cost;
}

TEST(AssignmentTest, MatchesBruteForceWithFiniteGateOnRandomRectangularMatrices) {
  int cases = 0;
  for (int seed = 0; seed < 400; ++seed) {
    std::mt19937 rng(seed);
    const int rows = 1 + seed % 6;
    const int cols = 1 + (seed / 6) % 6;  // Both rows > cols and rows < cols.
    const bool integers = seed % 3 == 0;
    const double gate = integers ? 3.0 : 5.0;
    const std::vector<double> cost = RandomCost(&rng, rows, cols, 0.25, integers);
    const std::vector<int> a = SolveAssignment(rows, cols, cost, gate);
    const auto [matched, sum] = Evaluate(rows, cols, cost, gate, a);
    const Best best = BruteForce(rows, cols, cost, gate);
    EXPECT_NEAR(sum + gate * (rows - matched), best.objective, 1e-9)
        << "seed " << seed << " " << rows << "x" << cols;
    EXPECT_NEAR(AssignmentObjective(rows, cols, cost, gate, a), best.objective, 1e-9);
    ++cases;
  }
  EXPECT_EQ(cases, 400);
}

TEST(AssignmentTest, InfiniteGateMaximisesMatchesThenMinimisesCost) {
  for (int seed = 0; seed < 400; ++seed) {
    std::mt19937 rng(1000 + seed);
    const int rows = 1 + seed % 6;
    const int cols = 1 + (seed / 6) % 6;
    const std::vector<double> cost = RandomCost(&rng, rows, cols, 0.4, seed % 2 == 0);
    const std::vector<int> a = SolveAssignment(rows, cols, cost, kInf);
    const auto [matched, sum] = Evaluate(rows, cols, cost, kInf, a);
    const Best best = BruteForce(rows, cols, cost, kInf);
    EXPECT_EQ(matched, best.matched) << "seed " << seed;
    EXPECT_NEAR(sum, best.objective, 1e-9) << "seed " << seed;
  }
}

TEST(AssignmentTest, PrefersTwoGoodPairsOverForcedCheapOne) {
  // Row 0 likes column 0 (1), row 1 only fits column 0 (2); row 0 - column 1
  // costs 8. Gate 10: matching both (8 + 2 = 10) beats 1 + one unmatched row
  // (1 + 10 = 11); gate 5 forbids the 8 and the cheap pair alone wins
  // (1 + 5 = 6 against 2 + 5 = 7).
  const std::vector<double> cost = {1, 8, 2, kInf};
  EXPECT_EQ(SolveAssignment(2, 2, cost, 10.0), (std::vector<int>{1, 0}));
  EXPECT_EQ(SolveAssignment(2, 2, cost, 5.0), (std::vector<int>{0, -1}));
  EXPECT_EQ(SolveAssignment(2, 2, cost, kInf), (std::vector<int>{1, 0}));
}

TEST(AssignmentTest, AllForbiddenRowsAndColumnsStayUnmatched) {
  // Row 1 and column 2 have no allowed pair.
  const std::vector<double> cost = {0.5,  3.0, kInf,  //
                                    kInf, 9.0, kInf,  // 9 >= gate: forbidden too.
                                    2.0,  0.1, kInf};
  const std::vector<int> a = SolveAssignment(3, 3, cost, 5.0);
  EXPECT_EQ(a, (std::vector<int>{0, -1, 1}));
  const std::vector<double> none(12, kInf);
  EXPECT_EQ(SolveAssignment(3, 4, none, kInf), (std::vector<int>{-1, -1, -1}));
  EXPECT_EQ(SolveAssignment(4, 3, none, 1.0), (std::vector<int>{-1, -1, -1, -1}));
}

TEST(AssignmentTest, EmptyMatricesGiveUnmatchedRows) {
  EXPECT_EQ(SolveAssignment(0, 3, {}, 1.0), std::vector<int>{});
  EXPECT_EQ(SolveAssignment(2, 0, {}, 1.0), (std::vector<int>{-1, -1}));
}

TEST(AssignmentTest, EqualCostsGiveTheDiagonalAndRepeatIdentically) {
  for (int rows = 1; rows <= 5; ++rows) {
    for (int cols = 1; cols <= 5; ++cols) {
      const std::vector<double> cost(rows * cols, 1.0);
      const std::vector<int> a = SolveAssignment(rows, cols, cost, 2.0);
      for (int r = 0; r < rows; ++r) EXPECT_EQ(a[r], r < cols ? r : -1) << rows << "x" << cols;
      EXPECT_EQ(SolveAssignment(rows, cols, cost, 2.0), a);
    }
  }
  // A random matrix with many ties gives the same answer every time.
  std::mt19937 rng(7);
  const std::vector<double> cost = RandomCost(&rng, 6, 5, 0.2, true);
  const std::vector<int> first = SolveAssignment(6, 5, cost, 3.0);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(SolveAssignment(6, 5, cost, 3.0), first);
}

TEST(AssignmentTest, NegativeCostsAreAllowed) {
  const std::vector<double> cost = {-5, -1, -2, -4};
  EXPECT_EQ(SolveAssignment(2, 2, cost, 0.0), (std::vector<int>{0, 1}));
}

TEST(AssignmentTest, LargeMatrixIsNoWorseThanGreedyAndNoBetterThanRowMinima) {
  // 60 x 50: no brute force, but the optimum can be no worse than the
  // greedy assignment and no better than the sum of row minima.
  std::mt19937 rng(3);
  const int rows = 60, cols = 50;
  const double gate = 4.0;
  const std::vector<double> cost = RandomCost(&rng, rows, cols, 0.3, false);
  const std::vector<int> a = SolveAssignment(rows, cols, cost, gate);
  const double obj = AssignmentObjective(rows, cols, cost, gate, a);
  Evaluate(rows, cols, cost, gate, a);
  double lower = 0.0;
  for (int r = 0; r < rows; ++r) {
    double best = gate;
    for (int c = 0; c < cols; ++c) {
      const double x = cost[r * cols + c];
      if (x < best) best = x;
    }
    lower += best;
  }
  std::vector<int> greedy(rows, -1);
  std::vector<char> used(cols, 0);
  for (int r = 0; r < rows; ++r) {
    int pick = -1;
    for (int c = 0; c < cols; ++c) {
      const double x = cost[r * cols + c];
      if (!used[c] && x < gate && (pick < 0 || x < cost[r * cols + pick])) pick = c;
    }
    if (pick >= 0) used[pick] = 1;
    greedy[r] = pick;
  }
  EXPECT_LE(obj, AssignmentObjective(rows, cols, cost, gate, greedy) + 1e-9);
  EXPECT_GE(obj, lower - 1e-9);
}

TEST(AssignmentTest, RejectsBadShapesAndNanGate) {
  EXPECT_THROW(SolveAssignment(2, 2, {1, 2, 3}, 1.0), core::UsageError);
  EXPECT_THROW(SolveAssignment(-1, 2, {}, 1.0), core::UsageError);
  EXPECT_THROW(SolveAssignment(1, 1, {1}, std::nan("")), core::UsageError);
}

}  // namespace
}  // namespace dsag::prep
