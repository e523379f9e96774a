# Checks that no world representation is named outside its own files (issue 45: a representation
# is a whole plug-in). Run as `cmake -DROOT=<repo> -P cmake/check_representation_names.cmake`:
# prints one line per string literal that names one (file, line, name) and exits non-zero if any.
#
# The names: every target kind (src/targets/kinds/<name>_target.cpp) and every encoder
# (src/pipeline/encoders/<name>_encoder.cpp). A name may appear in:
#  - a file whose name contains it or its partner's (the kind's, its head's, its encoder's,
#    their support files: pixel_target.cpp may name the vae encoder, vae_encoder.cpp pixel);
#  - the registries (target_kind.cpp, world_heads/registry.cpp, encoders/encoders.cpp) and the
#    study's arm table (pipeline/study/plan.cpp);
#  - for "dino" also the vision stem's backbone choice (model.vision.ego_encoder: resnet | dino),
#    a choice of the policy's image encoder, not of its world target.
# Comments and #include lines are not checked (a file may use another's code; the link is not a
# name in its logic); tests and configs are not scanned.
cmake_minimum_required(VERSION 3.16)
file(GLOB kind_files RELATIVE ${ROOT}/src/targets/kinds ${ROOT}/src/targets/kinds/*_target.cpp)
file(GLOB encoder_files RELATIVE ${ROOT}/src/pipeline/encoders ${ROOT}/src/pipeline/encoders/*_encoder.cpp)
# A kind and the encoder its file names (`k.encoder = "vae"`) are one representation: each
# side's files may name the other.
set(names "")
foreach(f ${kind_files} ${encoder_files})
  string(REGEX REPLACE "_(target|encoder)\\.cpp$" "" name "${f}")
  list(APPEND names ${name})
endforeach()
list(REMOVE_DUPLICATES names)
foreach(name ${names})
  set(group_${name} ${name})
endforeach()
foreach(f ${kind_files})
  string(REGEX REPLACE "_target\\.cpp$" "" kind "${f}")
  file(STRINGS ${ROOT}/src/targets/kinds/${f} encoder_lines REGEX "\\.encoder = \"[a-z0-9_]+\"")
  foreach(line ${encoder_lines})
    string(REGEX REPLACE ".*\\.encoder = \"([a-z0-9_]+)\".*" "\\1" encoder "${line}")
    list(APPEND group_${kind} ${encoder})
    list(APPEND group_${encoder} ${kind})
  endforeach()
endforeach()
if(names STREQUAL "")
  message("representation names: no src/targets/kinds/*_target.cpp under ${ROOT}")
  return()
endif()

set(exempt_all "src/targets/target_kind.cpp;src/model/world_heads/registry.cpp;src/pipeline/encoders/encoders.cpp;src/core/config_schema.cpp;src/pipeline/study/plan.cpp;src/pipeline/study/plan.h")
set(exempt_dino "src/model/vision_stem.cpp;include/egowam/model/vision_stem.h;src/model/wam.cpp;src/model/checkpoint.cpp;src/model/model_config.cpp;include/egowam/model/model_config.h")

file(GLOB_RECURSE files RELATIVE ${ROOT} ${ROOT}/src/*.cpp ${ROOT}/src/*.h ${ROOT}/include/*.h ${ROOT}/tools/*.cpp
     ${ROOT}/tools/*.h)
set(violations 0)
foreach(file ${files})
  if(file IN_LIST exempt_all)
    continue()
  endif()
  get_filename_component(base ${file} NAME)
  file(STRINGS ${ROOT}/${file} lines)
  set(number 0)
  foreach(line IN LISTS lines)
    math(EXPR number "${number} + 1")
    string(REGEX REPLACE "^[ \t]*(//|#[ \t]*include).*$" "" code "${line}")
    string(REGEX REPLACE "[ \t]//[ /].*$" "" code "${code}")
    if(NOT code MATCHES "\"")
      continue()
    endif()
    foreach(name ${names})
      set(own FALSE)
      foreach(member ${group_${name}})
        if(base MATCHES "${member}")
          set(own TRUE)
        endif()
      endforeach()
      if(own)
        continue()
      endif()
      if(name STREQUAL "dino" AND file IN_LIST exempt_dino)
        continue()
      endif()
      # The name as a word of a string literal: "pixel", "targets.pixel.weights", "pixel_pretrain".
      if(code MATCHES "\"([^\"]*[^a-z0-9\"])?${name}([^a-z0-9\"][^\"]*)?\"")
        string(STRIP "${line}" shown)
        message("representation names: ${file}:${number}: names '${name}': ${shown}")
        math(EXPR violations "${violations} + 1")
      endif()
    endforeach()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "representation names: ${violations} literal(s) name a representation outside its own files")
endif()
