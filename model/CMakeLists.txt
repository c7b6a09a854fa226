# model/: the DSAG generator. The config and the data conversion are plain
# C++; the network, its training, sampling and checkpoints need libtorch (one
# precompiled header for the two torch translation units).
foreach(_cfg ntu_xpose humanact12 uestc tiny)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/configs/dsag_${_cfg}.yaml)
endforeach()
file(READ ${CMAKE_SOURCE_DIR}/configs/dsag_ntu_xpose.yaml DSAG_CFG_NTU)
file(READ ${CMAKE_SOURCE_DIR}/configs/dsag_humanact12.yaml DSAG_CFG_HUMANACT12)
file(READ ${CMAKE_SOURCE_DIR}/configs/dsag_uestc.yaml DSAG_CFG_UESTC)
file(READ ${CMAKE_SOURCE_DIR}/configs/dsag_tiny.yaml DSAG_CFG_TINY)
configure_file(builtin_configs.cc.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_configs.cc @ONLY)
dsag_library(model_base
  SOURCES dsag_config.cc dsag_data.cc ${CMAKE_CURRENT_BINARY_DIR}/builtin_configs.cc
  DEPS dsag_core dsag_formats)
set(_model_sources torch_runtime.cc)
if(DSAG_WITH_TORCH)
  list(APPEND _model_sources dsag_net.cc dsag_train.cc)
endif()
dsag_library(model SOURCES ${_model_sources} DEPS dsag_core dsag_formats dsag_model_base)
if(DSAG_WITH_TORCH)
  target_link_libraries(dsag_model PUBLIC ${TORCH_LIBRARIES} dsag_classifier spdlog::spdlog)
  target_compile_definitions(dsag_model PRIVATE DSAG_WITH_TORCH=1)
  target_precompile_headers(dsag_model PRIVATE <torch/torch.h>)
endif()
