// Body-model files: the fixture written by NumPy (scripts/make_prep_fixtures.py),
// rest offsets from betas for 55, 52 and 24 joints, and bad files.
#include "prep/body_model.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rest_template.h"
#include "core/skeleton.h"
#include "formats/npy.h"
#include "tests/support/test_files.h"

namespace dsag::prep {
namespace {

namespace fs = std::filesystem;
using formats::NpyArray;
using formats::NpzArchive;

std::string Fixture(const char* name) {
  const char* root = std::getenv("DSAG_SOURCE_DIR");
  return std::string(root != nullptr ? root : ".") + "/tests/fixtures/body_model/" + name;
}

using TempDir = dsag::testing::TempDir;

constexpr int kV = 60, kS = 10;

// The script's shaped vertex i, coordinate c.
double Vertex(int i, int c, const std::vector<double>& betas) {
  const double t[3] = {0.01 * i, 0.02 * (i % 13) - 0.1, -0.005 * i};
  double v = t[c];
  for (size_t s = 0; s < betas.size() && s < kS; ++s)
    v += 0.001 * (i + 1) * (c + 1) * (s % 2 == 0 ? 1 : -1) / (s + 1.0) * betas[s];
  return v;
}
// The script's rest joint j (mean of vertices j and 55 + j % 5).
double Joint(int j, int c, const std::vector<double>& betas) {
  return 0.5 * (Vertex(j, c, betas) + Vertex(55 + j % 5, c, betas));
}

TEST(BodyModelFixtureTest, LoadsTheScriptsArrays) {
  const BodyModel m = LoadBodyModel(Fixture("tiny_smplx.npz"));
  EXPECT_EQ(m.num_vertices, kV);
  EXPECT_EQ(m.num_shapes, kS);
  EXPECT_EQ(m.num_joints, 55);
  EXPECT_EQ(m.parents, core::MakeSkeleton(core::Topology::kSmplx55).parents);
  ASSERT_EQ(m.v_template.size(), kV * 3u);
  EXPECT_DOUBLE_EQ(m.v_template[3 * 7 + 1], 0.02 * 7 - 0.1);
  ASSERT_EQ(m.shapedirs.size(), kV * 3u * kS);
  EXPECT_DOUBLE_EQ(m.shapedirs[(5 * 3 + 2) * kS + 3], 0.001 * 6 * 3 * -1 / 4.0);
  ASSERT_EQ(m.j_regressor.size(), 55u * kV);
  EXPECT_DOUBLE_EQ(m.j_regressor[12 * kV + 12], 0.5);
  EXPECT_DOUBLE_EQ(m.j_regressor[12 * kV + 57], 0.5);
}

TEST(BodyModelFixtureTest, RestOffsetsAreRegressedJointsChildMinusParent) {
  const BodyModel m = LoadBodyModel(Fixture("tiny_smplx.npz"));
  const core::Skeleton smplh = core::MakeSkeleton(core::Topology::kSmplh52);
  const std::vector<int>& smplx_of = core::Smplh52FromSmplx55();
  for (const std::vector<double>& betas :
       {std::vector<double>{},
        std::vector<double>{0.5, -1.0, 2.0, 0.0, 0.3, 0.1, -0.2, 1.5, 0.7, -0.9}}) {
    const std::vector<double> off =
        RestOffsetsFromBetas(m, betas.empty() ? nullptr : betas.data(), betas.size());
    ASSERT_EQ(off.size(), 52u * 3);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(off[c], 0.0);
    for (int k = 1; k < 52; ++k)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(off[3 * k + c],
                    Joint(smplx_of[k], c, betas) - Joint(smplx_of[smplh.parents[k]], c, betas),
                    1e-13)
            << k;
  }
}

TEST(BodyModelFixtureTest, BetasBeyondTheModelMustBeZero) {
  const BodyModel m = LoadBodyModel(Fixture("tiny_smplx.npz"));
  std::vector<double> betas(16, 0.0);
  betas[0] = 1.0;
  std::vector<double> ten(betas.begin(), betas.begin() + 10);
  EXPECT_EQ(RestOffsetsFromBetas(m, betas.data(), 16), RestOffsetsFromBetas(m, ten.data(), 10));
  betas[12] = 0.1;
  try {
    RestOffsetsFromBetas(m, betas.data(), 16);
    ADD_FAILURE() << "no throw";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "shapedirs");
  }
  EXPECT_THROW(RestOffsetsFromBetas(m, nullptr, 3), core::UsageError);
  BodyModel inconsistent = m;
  inconsistent.shapedirs.pop_back();
  EXPECT_THROW(RestOffsetsFromBetas(inconsistent, nullptr, 0), core::UsageError);
}

NpzArchive FixtureArchive() { return formats::ReadNpz(Fixture("tiny_smplx.npz")); }

std::string Write(const TempDir& dir, const NpzArchive& a, const char* name = "m.npz") {
  const std::string path = dir.path() + "/" + name;
  formats::WriteNpz(path, a, /*compressed=*/false);
  return path;
}

// The fixture cut to its first k joints with the parents of that topology.
NpzArchive FirstJoints(int k, const std::vector<int>& parents) {
  NpzArchive a = FixtureArchive();
  const std::vector<double> jr = a["J_regressor"].ToDouble();
  a["J_regressor"] =
      NpyArray::FromDouble({k, kV}, std::vector<double>(jr.begin(), jr.begin() + k * kV));
  std::vector<int64_t> table(2 * k);
  for (int j = 0; j < k; ++j) {
    table[j] = parents[j];
    table[k + j] = j;
  }
  a["kintree_table"] = NpyArray::FromInt64({2, k}, table);
  return a;
}

TEST(BodyModelTest, SmplhModelGivesItsOwnJoints) {
  TempDir dir;
  const std::vector<int> parents = core::MakeSkeleton(core::Topology::kSmplh52).parents;
  const BodyModel m = LoadBodyModel(Write(dir, FirstJoints(52, parents)));
  EXPECT_EQ(m.num_joints, 52);
  const std::vector<double> off = RestOffsetsFromBetas(m, nullptr, 0);
  for (int k = 1; k < 52; ++k)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(off[3 * k + c], Joint(k, c, {}) - Joint(parents[k], c, {}), 1e-13);
}

TEST(BodyModelTest, SmplModelTakesTemplateFingersScaledToItsArms) {
  TempDir dir;
  const std::vector<int> parents = core::MakeSkeleton(core::Topology::kSmpl24).parents;
  const BodyModel m = LoadBodyModel(Write(dir, FirstJoints(24, parents)));
  EXPECT_EQ(m.num_joints, 24);
  const std::vector<double> off = RestOffsetsFromBetas(m, nullptr, 0);
  for (int k = 1; k < 22; ++k)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(off[3 * k + c], Joint(k, c, {}) - Joint(parents[k], c, {}), 1e-13);
  const std::vector<double> tmpl =
      core::RestOffsets(core::MakeSkeleton(core::Topology::kSmplh52), core::kDefaultHeightM);
  auto len = [](const std::vector<double>& o, int j) {
    return Eigen::Vector3d(o[3 * j], o[3 * j + 1], o[3 * j + 2]).norm();
  };
  double arm = 0, tmpl_arm = 0;
  for (int j : {18, 19, 20, 21}) {
    arm += len(off, j);
    tmpl_arm += len(tmpl, j);
  }
  for (int k = 22; k < 52; ++k)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(off[3 * k + c], tmpl[3 * k + c] * arm / tmpl_arm, 1e-13);
}

void ExpectError(const std::string& path, const std::string& field, const std::string& part) {
  try {
    LoadBodyModel(path);
    ADD_FAILURE() << "no throw";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.source(), path);
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(BodyModelTest, WrongKintreeParentsThrowNamingKintreeTable) {
  TempDir dir;
  // SMPL-X with the left eye (23) hung on the left wrist.
  std::vector<int> parents = core::MakeSkeleton(core::Topology::kSmplx55).parents;
  parents[23] = 20;
  ExpectError(Write(dir, FirstJoints(55, parents)), "kintree_table",
              "parent of joint 23 is 20, expected 15");
  // A joint count no topology has.
  ExpectError(Write(dir, FirstJoints(30, parents)), "kintree_table", "K = 55");
  // Row 1 not the joint ids.
  NpzArchive a = FixtureArchive();
  std::vector<int64_t> t = a["kintree_table"].ToInt64();
  std::swap(t[55 + 3], t[55 + 4]);
  a["kintree_table"] = NpyArray::FromInt64({2, 55}, t);
  ExpectError(Write(dir, a), "kintree_table", "joint ids");
}

TEST(BodyModelTest, SparseJRegressorIsRejectedWithAdvice) {
  ExpectError(Fixture("sparse_jreg.npz"), "J_regressor", "convert it to a dense array");
}

TEST(BodyModelTest, MissingKeyWrongShapeAndNanThrow) {
  TempDir dir;
  NpzArchive a = FixtureArchive();
  a.erase("shapedirs");
  ExpectError(Write(dir, a), "shapedirs", "no member");
  NpzArchive b = FixtureArchive();
  b["v_template"] = NpyArray::FromDouble({kV, 2}, std::vector<double>(kV * 2));
  ExpectError(Write(dir, b), "v_template", "(60, 2)");
  NpzArchive c = FixtureArchive();
  c["J_regressor"] = NpyArray::FromDouble({55, kV - 1}, std::vector<double>(55 * (kV - 1)));
  ExpectError(Write(dir, c), "J_regressor", "expected shape (55, 60)");
  NpzArchive d = FixtureArchive();
  std::vector<double> v = d["v_template"].ToDouble();
  v[17] = NAN;
  d["v_template"] = NpyArray::FromDouble({kV, 3}, v);
  ExpectError(Write(dir, d), "v_template", "finite");
  EXPECT_THROW(LoadBodyModel(dir.path() + "/absent.npz"), core::InputError);
}

}  // namespace
}  // namespace dsag::prep
