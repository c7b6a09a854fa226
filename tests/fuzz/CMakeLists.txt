# Each fuzz target defines LLVMFuzzerTestOneInput. With -DDSAG_FUZZ=ON (clang)
# it links libFuzzer; otherwise it links replay_main.cc and runs as a ctest
# over its committed corpus in tests/fuzz/corpus/<target>/ (fmtlib's scheme).
function(dsag_fuzz_target name source)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  if(DSAG_FUZZ)
    add_executable(${name} ${source})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    add_executable(${name} ${source} replay_main.cc)
    add_test(NAME ${name}.replay
             COMMAND ${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
  target_link_libraries(${name} PRIVATE dsag_compile_options ${ARG_DEPS})
endfunction()

dsag_fuzz_target(fuzz_npy fuzz_npy.cc DEPS dsag_formats)
dsag_fuzz_target(fuzz_npz fuzz_npz.cc DEPS dsag_formats)
dsag_fuzz_target(fuzz_dataset fuzz_dataset.cc DEPS dsag_formats)
dsag_fuzz_target(fuzz_pickle fuzz_pickle.cc DEPS dsag_formats)
dsag_fuzz_target(fuzz_expose_params fuzz_expose_params.cc DEPS dsag_prep)
dsag_fuzz_target(fuzz_manifest fuzz_manifest.cc DEPS dsag_prep)
dsag_fuzz_target(fuzz_torch_state_dict fuzz_torch_state_dict.cc DEPS dsag_formats)
