# The message contract: IDL compiled by fastddsgen at build time into the library asparagus_msgs.
# Generated code lives only in the build tree.
find_program(FASTDDSGEN fastddsgen REQUIRED)

file(GLOB_RECURSE idl_abs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.idl")
set(idl_rel "")
set(generated "")
set(gen_dir "${CMAKE_CURRENT_BINARY_DIR}/gen")
foreach(f IN LISTS idl_abs)
  file(RELATIVE_PATH rel "${CMAKE_CURRENT_SOURCE_DIR}" "${f}")
  list(APPEND idl_rel "${rel}")
  get_filename_component(dir "${rel}" DIRECTORY)
  get_filename_component(name "${rel}" NAME_WE)
  foreach(suffix .cxx PubSubTypes.cxx .h PubSubTypes.h)
    list(APPEND generated "${gen_dir}/${dir}/${name}${suffix}")
  endforeach()
endforeach()

add_custom_command(
  OUTPUT ${generated}
  COMMAND ${CMAKE_COMMAND} -DFASTDDSGEN=${FASTDDSGEN} -DIDL_ROOT=${CMAKE_CURRENT_SOURCE_DIR}
          -DOUT_DIR=${gen_dir} "-DIDL_FILES=${idl_rel}"
          -P ${PROJECT_SOURCE_DIR}/cmake/generate_idl.cmake
  DEPENDS ${idl_abs} ${PROJECT_SOURCE_DIR}/cmake/generate_idl.cmake
  COMMENT "fastddsgen: generating the message types"
  VERBATIM)

add_library(asparagus_msgs STATIC ${generated})
target_include_directories(asparagus_msgs SYSTEM PUBLIC "${gen_dir}")
target_link_libraries(asparagus_msgs PUBLIC fastrtps fastcdr)
set_target_properties(asparagus_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Every type's IDL flattened into one text (MCAP schemas of recordings): idl/idl_schemas.h.
set(schemas_cc "${CMAKE_CURRENT_BINARY_DIR}/idl_schemas.cc")
add_custom_command(
  OUTPUT "${schemas_cc}"
  COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DIDL_ROOT=${CMAKE_CURRENT_SOURCE_DIR}
          -DOUT_CC=${schemas_cc} "-DIDL_FILES=${idl_rel}"
          -P ${PROJECT_SOURCE_DIR}/cmake/flatten_idl.cmake
  DEPENDS ${idl_abs} ${PROJECT_SOURCE_DIR}/cmake/flatten_idl.cmake
  COMMENT "flattening the IDL types into schema texts"
  VERBATIM)
add_library(asparagus_idl_schemas STATIC "${schemas_cc}")
asparagus_headers(asparagus_idl_schemas PUBLIC idl_schemas.h)
