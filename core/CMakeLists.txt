dsag_library(core
  SOURCES
    skeleton.cc
    sequence.cc
    rotation.cc
    kinematics.cc
    rest_template.cc
    resample.cc
    logging.cc
    version.cc
    file_io.cc
    canonical.cc
    launcher.cc
  DEPS
    Eigen3::Eigen TBB::tbb spdlog::spdlog fmt::fmt)
# Only version.cc sees the revision, so a new commit recompiles one file.
set_source_files_properties(version.cc PROPERTIES COMPILE_DEFINITIONS
  "DSAG_VERSION=\"${PROJECT_VERSION}\";DSAG_GIT_SHA=\"${DSAG_GIT_SHA}\"")
