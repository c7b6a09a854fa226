# Every *_test.cc here is one GoogleTest executable.
file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(_src ${_tests})
  get_filename_component(_name ${_src} NAME_WE)
  dsag_test(prep_${_name} SOURCES ${_src} DEPS dsag_prep dsag_synth)
endforeach()

