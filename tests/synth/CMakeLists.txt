# Every *_test.cc here is one GoogleTest executable.
file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(_src ${_tests})
  get_filename_component(_name ${_src} NAME_WE)
  dsag_test(synth_${_name} SOURCES ${_src} DEPS dsag_synth dsag_prep)
endforeach()

# The interop test runs the dsag binary (through tests/cli's helper) and
# Debian's python3 on what it writes.
if(TARGET synth_python_interop_test)
  target_sources(synth_python_interop_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/cli/run_dsag.cc)
  target_compile_definitions(synth_python_interop_test PRIVATE
    DSAG_BINARY_PATH="$<TARGET_FILE:dsag>" DSAG_PYTHON="${DSAG_PYTHON}")
  add_dependencies(synth_python_interop_test dsag)
endif()
