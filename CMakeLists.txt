cmake_minimum_required(VERSION 3.25)
project(asparagus_perception LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Build type Asan: every target under AddressSanitizer and UndefinedBehaviorSanitizer, any report
# fatal (gcc or clang; README.md "Sanitizers"). Asserts stay on.
set(CMAKE_CXX_FLAGS_ASAN "-O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all")
set(CMAKE_C_FLAGS_ASAN "${CMAKE_CXX_FLAGS_ASAN}")
set(CMAKE_EXE_LINKER_FLAGS_ASAN "-fsanitize=address,undefined")
set(CMAKE_SHARED_LINKER_FLAGS_ASAN "-fsanitize=address,undefined")
# The libFuzzer targets of fuzz/ (clang only, with build type Asan; scripts/fuzz.sh builds them in
# their own tree, build/fuzz): every library is compiled with the fuzzer's coverage hooks.
option(ASPARAGUS_FUZZ "build the libFuzzer targets of fuzz/ (clang, build type Asan)" OFF)
if(ASPARAGUS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_BUILD_TYPE STREQUAL "Asan")
    message(FATAL_ERROR "ASPARAGUS_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++) and CMAKE_BUILD_TYPE=Asan")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
# Every executable in build/bin, so scripts find them in one place.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d video)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Protobuf 3.21 REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
# MCAP chunk compression and CRC32 (recording/).
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

# Warnings as errors for our own code only (generated code is compiled without them).
function(asparagus_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
endfunction()

include(cmake/asparagus_headers.cmake)

# A static library of protobuf messages. Paths are relative to the calling folder; imports are
# relative to the project root (import "common/config/dds.proto"), and so are the generated headers
# ("common/config/rig.pb.h"), in a folder of the library's own (build/proto/<name>/): only what links
# the library sees them.
function(asparagus_proto_library name)
  set(srcs "")
  set(out_dir "${PROJECT_BINARY_DIR}/proto/${name}")
  file(MAKE_DIRECTORY "${out_dir}")
  foreach(proto IN LISTS ARGN)
    get_filename_component(abs "${proto}" ABSOLUTE)
    file(RELATIVE_PATH rel "${PROJECT_SOURCE_DIR}" "${abs}")
    string(REGEX REPLACE "\\.proto$" "" stem "${rel}")
    set(out_cc "${out_dir}/${stem}.pb.cc")
    set(out_h "${out_dir}/${stem}.pb.h")
    add_custom_command(OUTPUT "${out_cc}" "${out_h}"
      COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR} --cpp_out=${out_dir} "${abs}"
      DEPENDS "${abs}" protobuf::protoc
      COMMENT "protoc ${rel}" VERBATIM)
    list(APPEND srcs "${out_cc}")
  endforeach()
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} SYSTEM PUBLIC "${out_dir}")
  target_link_libraries(${name} PUBLIC protobuf::libprotobuf)
  if(NOT name STREQUAL "asparagus_config_proto")
    target_link_libraries(${name} PUBLIC asparagus_config_proto)
  endif()
endfunction()

enable_testing()
include(GoogleTest)

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(sim)
add_subdirectory(camera_node)
add_subdirectory(fusion_node)
# The node executables (DDS wiring) are added by the integrator, beside the node libraries.
add_subdirectory(fusion_node/node)
add_subdirectory(harness)
add_subdirectory(tracker_node)
add_subdirectory(tracker_node/node)
add_subdirectory(calib_node)
add_subdirectory(calib_node/node)
add_subdirectory(recording)
add_subdirectory(recording/node)
add_subdirectory(monitoring)
add_subdirectory(deploy)
add_subdirectory(tests)
if(ASPARAGUS_FUZZ)
  add_subdirectory(fuzz)
endif()
