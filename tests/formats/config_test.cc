#include "formats/config.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace dsag::formats {
namespace {

struct SolverOptions {
  int max_iterations = 50;      // Iterations of the solver.
  double tolerance = 1e-6;      // Function tolerance.
  bool use_robust_loss = true;  // Huber on the data term.
  std::string linear_solver = "sparse_normal_cholesky";
  std::vector<double> weights = {1.0, 2.0};
  std::vector<int> ids = {};
  std::vector<std::string> names = {};

  void Bind(ConfigBinder* b) {
    b->Bind("solver.max_iterations", &max_iterations, "iterations of the solver");
    b->Bind("solver.tolerance", &tolerance);
    b->Bind("solver.linear_solver", &linear_solver);
    b->Bind("use_robust_loss", &use_robust_loss);
    b->Bind("weights", &weights);
    b->Bind("ids", &ids);
    b->Bind("names", &names);
  }
};

TEST(ConfigTest, LoadsNestedKeysIntoFields) {
  SolverOptions o;
  ConfigBinder b;
  o.Bind(&b);
  b.LoadString(
      "solver:\n  max_iterations: 7\n  tolerance: 1e-3\nuse_robust_loss: false\n"
      "weights: [0.5, 4]\nids: [3, 1]\nnames: [a, b]\n",
      "test.yaml");
  EXPECT_EQ(o.max_iterations, 7);
  EXPECT_DOUBLE_EQ(o.tolerance, 1e-3);
  EXPECT_FALSE(o.use_robust_loss);
  EXPECT_EQ(o.weights, (std::vector<double>{0.5, 4.0}));
  EXPECT_EQ(o.ids, (std::vector<int>{3, 1}));
  EXPECT_EQ(o.names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(o.linear_solver, "sparse_normal_cholesky");  // Untouched keys keep defaults.
}

TEST(ConfigTest, RejectsUnknownKeyAndSuggestsClosest) {
  SolverOptions o;
  ConfigBinder b;
  o.Bind(&b);
  try {
    b.LoadString("solver:\n  max_iteration: 7\n", "refine.yaml");
    FAIL() << "unknown key accepted";
  } catch (const core::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("refine.yaml"), std::string::npos) << what;
    EXPECT_NE(what.find("solver.max_iteration"), std::string::npos) << what;
    EXPECT_NE(what.find("did you mean 'solver.max_iterations'"), std::string::npos) << what;
    EXPECT_EQ(e.field(), "solver.max_iteration");
  }
  EXPECT_EQ(o.max_iterations, 50);
}

TEST(ConfigTest, RejectsUnknownTopLevelSection) {
  SolverOptions o;
  ConfigBinder b;
  o.Bind(&b);
  EXPECT_THROW(b.LoadString("optimizer:\n  steps: 3\n", "x.yaml"), core::InputError);
}

TEST(ConfigTest, RejectsWrongTypesNamingTheKey) {
  SolverOptions o;
  ConfigBinder b;
  o.Bind(&b);
  try {
    b.LoadString("solver:\n  max_iterations: many\n", "x.yaml");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "solver.max_iterations");
    EXPECT_NE(std::string(e.what()).find("expected an integer"), std::string::npos);
  }
  EXPECT_THROW(b.LoadString("weights: 3\n", "x.yaml"), core::InputError);
  EXPECT_THROW(b.LoadString("use_robust_loss: maybe\n", "x.yaml"), core::InputError);
  EXPECT_THROW(b.LoadString("solver: [1, 2\n", "x.yaml"), core::InputError);  // Malformed.
  EXPECT_THROW(b.LoadString("- a\n- b\n", "x.yaml"), core::InputError);       // Not a map.
}

TEST(ConfigTest, EmptyDocumentChangesNothing) {
  SolverOptions o;
  ConfigBinder b;
  o.Bind(&b);
  b.LoadString("", "empty.yaml");
  EXPECT_EQ(o.max_iterations, 50);
}

TEST(ConfigTest, DumpLoadsBackToTheSameValues) {
  SolverOptions a;
  ConfigBinder ba;
  a.Bind(&ba);
  a.max_iterations = 11;
  a.tolerance = 0.1 + 0.2;  // Needs all 17 digits to survive.
  a.names = {"x", "y z"};
  a.ids = {};
  const std::string text = ba.Dump();

  SolverOptions b;
  ConfigBinder bb;
  b.Bind(&bb);
  bb.LoadString(text, "dump");
  EXPECT_EQ(b.max_iterations, 11);
  EXPECT_EQ(b.tolerance, a.tolerance);
  EXPECT_EQ(b.names, a.names);
  EXPECT_TRUE(b.ids.empty());
  // The help comment sits on its own key's line.
  EXPECT_NE(text.find("max_iterations: 11  # iterations of the solver"), std::string::npos) << text;
}

TEST(ConfigTest, MissingFileIsAnInputError) {
  ConfigBinder b;
  EXPECT_THROW(b.LoadFile("/nonexistent/dsag.yaml"), core::InputError);
}

TEST(ConfigTest, EditDistanceCountsEdits) {
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(EditDistance("", "abc"), 3u);
  EXPECT_EQ(EditDistance("same", "same"), 0u);
}

TEST(ConfigTest, LoadsATableOfScalarMapsAndDumpsItBack) {
  ConfigBinder::Table rows;
  ConfigBinder b;
  b.Bind("classes", &rows, "the class table");
  b.LoadString("classes:\n  - {id: 1, name: drink water, keep: true}\n  - {id: 50, name: punch}\n",
               "t.yaml");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("id"), "1");
  EXPECT_EQ(rows[0].at("name"), "drink water");
  EXPECT_EQ(rows[1].count("keep"), 0u);
  ConfigBinder::Table again;
  ConfigBinder b2;
  b2.Bind("classes", &again);
  b2.LoadString(b.Dump(), "dump");
  EXPECT_EQ(again, rows);
  EXPECT_THROW(b.LoadString("classes: [{id: [1, 2]}]\n", "t.yaml"), core::InputError);
  EXPECT_THROW(b.LoadString("classes: {id: 1}\n", "t.yaml"), core::InputError);
}

TEST(ConfigTest, SetOverridesOneNestedKey) {
  int iterations = 5;
  double weight = 1.0;
  std::vector<int> views;
  ConfigBinder b;
  b.Bind("solver.max_iterations", &iterations);
  b.Bind("data.weight", &weight);
  b.Bind("views", &views);
  b.Set("solver.max_iterations=12", "--set");
  b.Set("views=[3, 1, 2, 2]", "--set");
  EXPECT_EQ(iterations, 12);
  EXPECT_EQ(views, (std::vector<int>{3, 1, 2, 2}));
  EXPECT_DOUBLE_EQ(weight, 1.0);
  try {
    b.Set("solver.max_iteration=3", "--set");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'solver.max_iterations'"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(b.Set("no_equals_sign", "--set"), core::InputError);
  EXPECT_THROW(b.Set("data.weight=abc", "--set"), core::InputError);
}

TEST(ConfigTest, PrefixPutsLaterKeysInASection) {
  int a = 0, b_value = 0;
  ConfigBinder b;
  b.Bind("top", &a);
  b.SetPrefix("refine");
  b.Bind("solver.max_iterations", &b_value);
  b.SetPrefix("");
  b.LoadString("top: 1\nrefine:\n  solver:\n    max_iterations: 9\n", "t.yaml");
  EXPECT_EQ(a, 1);
  EXPECT_EQ(b_value, 9);
  EXPECT_EQ(b.Keys(), (std::vector<std::string>{"top", "refine.solver.max_iterations"}));
}

}  // namespace
}  // namespace dsag::formats
