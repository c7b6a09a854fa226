find_package(GTest REQUIRED)
include(GoogleTest)

# Interop tests call Debian's interpreter explicitly: a python3 earlier on PATH
# may lack python3-numpy / python3-h5py / python3-joblib.
set(DSAG_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy, h5py and joblib for interop tests")

add_subdirectory(core)
add_subdirectory(formats)
add_subdirectory(cli)
add_subdirectory(render)
add_subdirectory(refine)
add_subdirectory(prep)
add_subdirectory(synth)
add_subdirectory(fuzz)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/metrics/CMakeLists.txt)
  add_subdirectory(metrics)
endif()
if(DSAG_WITH_TORCH)
  add_subdirectory(classifier)
  add_subdirectory(model)
endif()

# The docs' examples run as tests: every ```sh and ```python block of every
# page (docs/*.md and the README), in order, in one fresh folder
# (tests/docs/snippets_test.sh); a block that cannot run says why before it.
file(GLOB _docs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/docs/*.md)
list(APPEND _docs ${CMAKE_SOURCE_DIR}/README.md)
set(DSAG_TORCH_SNIPPET_DOCS METRICS MODEL CLASSIFIER CLI)  # classifiers, generators, metrics score
foreach(_path ${_docs})
  get_filename_component(_doc ${_path} NAME_WE)
  file(STRINGS ${_path} _blocks REGEX "^```(sh|python)$")
  if(NOT _blocks)
    continue()
  endif()
  if(NOT DSAG_WITH_TORCH AND _doc IN_LIST DSAG_TORCH_SNIPPET_DOCS)
    continue()
  endif()
  add_test(NAME docs_${_doc}_snippets
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/snippets_test.sh
                   ${_path} $<TARGET_FILE_DIR:dsag> ${DSAG_PYTHON})
endforeach()

# The environment around the readers (tests/robustness/): concurrent runs,
# full disks (a tmpfs, as root), outputs over inputs, odd names, hostile sizes.
add_test(NAME robustness
         COMMAND ${DSAG_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/robustness/robustness_test.py
                 $<TARGET_FILE_DIR:dsag>)
set_tests_properties(robustness PROPERTIES TIMEOUT 900)

# docs/TOPOLOGY.md's tables are `dsag topology --markdown` (from core's tables).
add_test(NAME docs_TOPOLOGY_tables
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/topology_test.sh $<TARGET_FILE:dsag>
                 ${CMAKE_SOURCE_DIR}/docs/TOPOLOGY.md)
