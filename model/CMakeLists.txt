# model/: the DSAG generator (libtorch). Today it holds the torch runtime
# set-up every torch command shares; the generator arrives with its issue.
dsag_library(model SOURCES torch_runtime.cc DEPS dsag_core dsag_formats)
if(DSAG_WITH_TORCH)
  target_link_libraries(dsag_model PUBLIC ${TORCH_LIBRARIES})
  target_compile_definitions(dsag_model PRIVATE DSAG_WITH_TORCH=1)
endif()
