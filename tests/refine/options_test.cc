#include "refine/options.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "formats/config.h"

namespace dsag::refine {
namespace {

std::filesystem::path SourceDir() {
  if (const char* dir = std::getenv("DSAG_SOURCE_DIR")) return dir;
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path();
}

std::string Dump(RefineOptions o) {
  formats::ConfigBinder b;
  o.Bind(&b);
  return b.Dump();
}

TEST(RefineOptionsTest, DefaultsAreValid) { EXPECT_EQ(RefineOptions().Check(), ""); }

TEST(RefineOptionsTest, ShippedConfigEqualsDefaults) {
  const std::string path = (SourceDir() / "configs" / "refine.yaml").string();
  const RefineOptions loaded = LoadRefineOptions(path);
  EXPECT_EQ(Dump(loaded), Dump(RefineOptions()));
}

TEST(RefineOptionsTest, ChecksEveryChoiceAndRange) {
  auto reason = [](auto edit) {
    RefineOptions o;
    edit(o);
    return o.Check();
  };
  EXPECT_NE(reason([](RefineOptions& o) { o.method = "kalman"; }).find("method"),
            std::string::npos);
  EXPECT_NE(reason([](RefineOptions& o) { o.loss = "tukey"; }).find("loss"), std::string::npos);
  EXPECT_NE(reason([](RefineOptions& o) { o.rotation_weight = 0; }).find("rotation_weight"),
            std::string::npos);
  EXPECT_NE(reason([](RefineOptions& o) {
              o.root_acceleration_weight = -1;
            }).find("root_acceleration_weight"),
            std::string::npos);
  EXPECT_NE(reason([](RefineOptions& o) { o.finger_angle_min = 3; }).find("finger_angle_min"),
            std::string::npos);
  EXPECT_NE(reason([](RefineOptions& o) { o.savgol_window = 6; }).find("savgol_window"),
            std::string::npos);
  EXPECT_NE(reason([](RefineOptions& o) { o.on_failure = "drop"; }).find("on_failure"),
            std::string::npos);
  EXPECT_NE(reason([](RefineOptions& o) { o.max_iterations = 0; }).find("max_iterations"),
            std::string::npos);
}

TEST(RefineOptionsTest, LoadingRejectsUnknownKeysAndInvalidValues) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string typo = (dir / "dsag_refine_typo.yaml").string();
  const std::string bad = (dir / "dsag_refine_bad.yaml").string();
  std::ofstream(typo) << "smoothness:\n  rotation_acceleration_weigth: 3\n";
  std::ofstream(bad) << "baselines:\n  savgol_window: 4\n";
  try {
    LoadRefineOptions(typo);
    FAIL() << "typo accepted";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.field(), "smoothness.rotation_acceleration_weigth");
  }
  EXPECT_THROW(LoadRefineOptions(bad), core::UsageError);
  std::filesystem::remove(typo);
  std::filesystem::remove(bad);
}

}  // namespace
}  // namespace dsag::refine
