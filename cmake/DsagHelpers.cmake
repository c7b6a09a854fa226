# Shared compile settings for every dsag target.
add_library(dsag_compile_options INTERFACE)
target_compile_options(dsag_compile_options INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wno-unused-parameter>)
target_include_directories(dsag_compile_options INTERFACE ${CMAKE_SOURCE_DIR})

if(DSAG_SANITIZE)
  set(_dsag_san -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_compile_options(dsag_compile_options INTERFACE ${_dsag_san})
  target_link_options(dsag_compile_options INTERFACE ${_dsag_san})
  # Eigen turns its "malloc is already aligned" assumption off under ASan and
  # then frees with its own offset scheme, which breaks on matrices allocated
  # inside the (uninstrumented) Debian Ceres library. glibc's malloc is 16-byte
  # aligned, all Eigen needs without -mavx, so keep the assumption on.
  target_compile_definitions(dsag_compile_options INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

if(DSAG_FUZZ)
  # Instrument the libraries too, not only the fuzz targets' own sources, so
  # libFuzzer sees coverage of the parsers it drives.
  set(_dsag_fuzz -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  target_compile_options(dsag_compile_options INTERFACE ${_dsag_fuzz})
  target_link_options(dsag_compile_options INTERFACE -fsanitize=address,undefined)
endif()

# dsag_library(NAME SOURCES ... DEPS ...): one library target per folder,
# named dsag_<folder>.
function(dsag_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(dsag_${name} STATIC ${ARG_SOURCES})
  target_link_libraries(dsag_${name} PUBLIC dsag_compile_options ${ARG_DEPS})
endfunction()

# dsag_test(NAME SOURCES ... DEPS ...): a GoogleTest executable registered with ctest.
function(dsag_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE dsag_compile_options ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                       PROPERTIES ENVIRONMENT "DSAG_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
                       DISCOVERY_TIMEOUT 60)
endfunction()
