# End-to-end tests of the dsag binary: they run it as a user would.
file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
if(NOT DSAG_WITH_TORCH)
  # These run commands of dsag-torch, which needs libtorch.
  list(FILTER _tests EXCLUDE REGEX "(classifier_commands|score_commands|generator_commands|demo|basics|help|json_output)_test\\.cc$")
endif()
foreach(_src ${_tests})
  get_filename_component(_name ${_src} NAME_WE)
  dsag_test(cli_${_name} SOURCES ${_src} run_dsag.cc DEPS dsag_cli_common dsag_formats dsag_core dsag_render nlohmann_json::nlohmann_json)
  target_compile_definitions(cli_${_name} PRIVATE DSAG_BINARY_PATH="$<TARGET_FILE:dsag>"
                             DSAG_PYTHON="${DSAG_PYTHON}")
  add_dependencies(cli_${_name} dsag)
  if(DSAG_WITH_GLOO)
    target_compile_definitions(cli_${_name} PRIVATE DSAG_WITH_GLOO=1)
  endif()
endforeach()

# The help test compares `--help` with the option structs' defaults.
if(TARGET cli_help_test)
  target_link_libraries(cli_help_test PRIVATE dsag_prep dsag_synth dsag_metrics)
endif()
