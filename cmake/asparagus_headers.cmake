# asparagus_headers(<target> [PUBLIC <header>...] [PRIVATE <header>...])
#
# A target's include path is its own headers and those of the targets it links, never the source
# tree, so that the compiler refuses a wrong include. Each header named here is linked (a symlink)
# into ${PROJECT_BINARY_DIR}/include/<target>/<its path in the tree> (PRIVATE ones into
# include/<target>.private/), and that folder is the target's include directory: includes stay
# written from the top of the tree (#include "fusion_node/hypotheses.h"), and resolve only where the
# header belongs to the target or to a target it links (transitively through PUBLIC links).
# PUBLIC headers are seen by the target and its consumers; PRIVATE ones by the target alone (a
# library's internal/ headers, an executable's own). Paths are relative to the calling folder. A
# header belongs to one target: naming it twice is an error.
function(asparagus_headers target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "PUBLIC;PRIVATE")
  get_target_property(type ${target} TYPE)
  set(public_scope PUBLIC)
  if(type STREQUAL "INTERFACE_LIBRARY")
    set(public_scope INTERFACE)
  endif()
  foreach(scope PUBLIC PRIVATE)
    if(NOT arg_${scope})
      continue()
    endif()
    set(dir "${PROJECT_BINARY_DIR}/include/${target}")
    set(include_scope ${public_scope})
    if(scope STREQUAL "PRIVATE")
      string(APPEND dir ".private")
      set(include_scope PRIVATE)
    endif()
    file(REMOVE_RECURSE "${dir}")
    foreach(header IN LISTS arg_${scope})
      _asparagus_stage_header("${target}" "${header}" "${dir}")
    endforeach()
    target_include_directories(${target} ${include_scope} "$<BUILD_INTERFACE:${dir}>")
  endforeach()
endfunction()

function(_asparagus_stage_header target header dir)
  get_filename_component(abs "${header}" ABSOLUTE)
  if(NOT EXISTS "${abs}")
    message(FATAL_ERROR "asparagus_headers(${target}): no header ${abs}")
  endif()
  file(RELATIVE_PATH rel "${PROJECT_SOURCE_DIR}" "${abs}")
  get_property(owner GLOBAL PROPERTY "asparagus_header_owner:${rel}")
  if(owner)
    message(FATAL_ERROR "asparagus_headers(${target}): ${rel} already belongs to ${owner}")
  endif()
  set_property(GLOBAL PROPERTY "asparagus_header_owner:${rel}" "${target}")
  get_filename_component(sub "${dir}/${rel}" DIRECTORY)
  file(MAKE_DIRECTORY "${sub}")
  file(CREATE_LINK "${abs}" "${dir}/${rel}" SYMBOLIC)
endfunction()

# A folder for what the build generates for one target alone (a generated header), on that target's
# include path only.
function(asparagus_generated_dir target out_var)
  set(dir "${PROJECT_BINARY_DIR}/include/${target}.generated")
  target_include_directories(${target} PRIVATE "${dir}")
  set(${out_var} "${dir}" PARENT_SCOPE)
endfunction()
