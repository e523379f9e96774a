# Checks what the area libraries link, from the closures CMakeLists.txt wrote at configure time
# (egowam_link_closures: every egowam_* library's transitive egowam_* and torch dependencies).
# Run as `cmake -DCLOSURES=<file> -P cmake/check_links.cmake`: one line per violation, non-zero
# exit if any. The rules (docs/architecture.md): the policy server and the evaluation take what
# they know of runs from egowam_run, never the trainer; the run area stays torch-free.
cmake_minimum_required(VERSION 3.16)  # IN_LIST
include(${CLOSURES})
set(rules
  "egowam_serve:egowam_train"
  "egowam_eval:egowam_train"
  "egowam_policy:egowam_train"
  "egowam_run:egowam_train"
  "egowam_run:torch")
set(violations 0)
foreach(rule ${rules})
  string(REPLACE ":" ";" pair "${rule}")
  list(GET pair 0 library)
  list(GET pair 1 forbidden)
  if(NOT DEFINED closure_${library})
    message("links: ${library}: no closure recorded (a library of that name is gone?)")
    math(EXPR violations "${violations} + 1")
  elseif("${forbidden}" IN_LIST closure_${library})
    message("links: ${library} links ${forbidden} (through: ${closure_${library}})")
    math(EXPR violations "${violations} + 1")
  endif()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "links: ${violations} forbidden link(s)")
endif()
message(STATUS "links: ${CLOSURES}: every rule holds")
