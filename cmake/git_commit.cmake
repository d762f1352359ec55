# Run at every build (cmake -P): writes OUT, the commit of the checkout at SRC, so that
# tool.git_commit and --version name the code that was built, not the one that was
# configured. 12 hex digits, "-dirty" when tracked files differ from it, "unknown"
# outside a git checkout. OUT is rewritten only when that text changes, so an
# unchanged checkout recompiles nothing.
set(commit "unknown")
if(GIT)
  execute_process(COMMAND "${GIT}" rev-parse --short=12 HEAD WORKING_DIRECTORY "${SRC}"
                  OUTPUT_VARIABLE c OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE r)
  if(r EQUAL 0 AND c)
    set(commit "${c}")
    execute_process(COMMAND "${GIT}" diff --quiet HEAD -- WORKING_DIRECTORY "${SRC}" RESULT_VARIABLE d
                    OUTPUT_QUIET ERROR_QUIET)
    if(NOT d EQUAL 0)
      string(APPEND commit "-dirty")
    endif()
  endif()
endif()
set(text "// Generated at build time by cmake/git_commit.cmake.\n#pragma once\nnamespace bvhlab::build_info {\ninline constexpr const char* kGitCommit = \"${commit}\";\n}  // namespace bvhlab::build_info\n")
set(old "")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
