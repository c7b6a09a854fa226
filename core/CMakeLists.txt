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
# Build provenance: the git revision is written into every output file.
# cmake/GitSha.cmake runs at every build and rewrites the header only when
# the revision changes; only version.cc includes it, so a new commit
# recompiles one file.
set(DSAG_GIT_SHA_HEADER ${CMAKE_BINARY_DIR}/generated/dsag_git_sha.h)
add_custom_target(dsag_git_sha
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${CMAKE_SOURCE_DIR} -DOUT=${DSAG_GIT_SHA_HEADER}
          -P ${CMAKE_SOURCE_DIR}/cmake/GitSha.cmake
  BYPRODUCTS ${DSAG_GIT_SHA_HEADER}
  COMMENT "dsag: git revision"
  VERBATIM)
add_dependencies(dsag_core dsag_git_sha)
set_source_files_properties(version.cc PROPERTIES COMPILE_DEFINITIONS "DSAG_VERSION=\"${PROJECT_VERSION}\"")
target_include_directories(dsag_core PRIVATE ${CMAKE_BINARY_DIR}/generated)
