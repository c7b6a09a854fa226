dsag_library(core
  SOURCES
    skeleton.cc
    sequence.cc
    rotation.cc
    kinematics.cc
    rest_template.cc
    resample.cc
    logging.cc
  DEPS
    Eigen3::Eigen TBB::tbb spdlog::spdlog fmt::fmt)
