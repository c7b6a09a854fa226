# classifier/: the built-in skeleton classifier (libtorch). Sources arrive
# with that capability.
add_library(dsag_classifier INTERFACE)
target_link_libraries(dsag_classifier INTERFACE dsag_core dsag_formats)
if(DSAG_WITH_TORCH)
  target_link_libraries(dsag_classifier INTERFACE ${TORCH_LIBRARIES})
endif()
