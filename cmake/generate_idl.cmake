# Runs fastddsgen once over all IDL files (one JVM start), then copies each file's own outputs into
# OUT_DIR/<package>/msg/. fastddsgen also emits every included file beside the one that includes
# it; those copies are discarded so that each type is compiled exactly once.
# Arguments: FASTDDSGEN, IDL_ROOT, OUT_DIR, IDL_FILES (';'-separated, relative to IDL_ROOT).
set(scratch "${OUT_DIR}/.fastddsgen")
file(REMOVE_RECURSE "${scratch}")
file(MAKE_DIRECTORY "${scratch}")
set(inputs "")
foreach(rel IN LISTS IDL_FILES)
  list(APPEND inputs "${IDL_ROOT}/${rel}")
endforeach()
execute_process(
  COMMAND "${FASTDDSGEN}" -cs -replace -typeros2 -I "${IDL_ROOT}" -d "${scratch}" ${inputs}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR err MATCHES "ERROR|error")
  message(FATAL_ERROR "fastddsgen failed (${rc}):\n${out}\n${err}")
endif()
foreach(rel IN LISTS IDL_FILES)
  get_filename_component(dir "${rel}" DIRECTORY)
  get_filename_component(name "${rel}" NAME_WE)
  file(MAKE_DIRECTORY "${OUT_DIR}/${dir}")
  foreach(suffix .h .cxx PubSubTypes.h PubSubTypes.cxx)
    if(NOT EXISTS "${scratch}/${name}${suffix}")
      message(FATAL_ERROR "fastddsgen did not write ${name}${suffix} for ${rel}")
    endif()
    file(COPY_FILE "${scratch}/${name}${suffix}" "${OUT_DIR}/${dir}/${name}${suffix}" ONLY_IF_DIFFERENT)
  endforeach()
endforeach()
file(REMOVE_RECURSE "${scratch}")
