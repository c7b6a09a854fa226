# Writes OUT (a header defining DSAG_GIT_SHA) from the checkout at SOURCE:
# the short revision, with "-dirty" when tracked files differ from it, or
# "unknown" outside a git checkout. Run at every build (core/CMakeLists.txt),
# it rewrites OUT only when the text changes, so a build after a commit
# recompiles version.cc alone and every output names the revision that
# built it (configure time alone went stale after the next commit).
execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY "${SOURCE}"
                OUTPUT_VARIABLE sha OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE failed ERROR_QUIET)
if(failed OR NOT sha)
  set(sha "unknown")
else()
  execute_process(COMMAND git status --porcelain --untracked-files=no
                  WORKING_DIRECTORY "${SOURCE}"
                  OUTPUT_VARIABLE changes OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(changes)
    string(APPEND sha "-dirty")
  endif()
endif()
set(text "#define DSAG_GIT_SHA \"${sha}\"\n")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
