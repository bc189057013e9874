cmake_minimum_required(VERSION 3.25)
project(widebvh LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Vulkan REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
# SPIRV-Tools (Debian spirv-tools) and the SPIR-V headers (spirv-headers):
# the reflection test reads the compiled kernels with them.
find_package(SPIRV-Tools REQUIRED)
find_path(SPIRV_HEADERS_INCLUDE_DIR spirv/unified1/spirv.hpp REQUIRED)
find_program(GLSLANG glslangValidator REQUIRED)

# --- Shaders: every shaders/**/*.comp is compiled to SPIR-V at build time and
# embedded in the binary, keyed by its path without extension ("bvh/morton").
file(GLOB_RECURSE SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.comp)
set(SPIRV_DIR ${CMAKE_CURRENT_BINARY_DIR}/spirv)
set(SHADER_HEADERS)
set(SHADER_TABLE "")
set(SHADER_INCLUDES "")
foreach(src ${SHADER_SOURCES})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR}/shaders ${src})
  string(REGEX REPLACE "\\.comp$" "" key ${rel})
  string(MAKE_C_IDENTIFIER "spirv_${key}" var)
  set(out ${SPIRV_DIR}/${key}.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${SPIRV_DIR}/${rel}/..
    COMMAND ${GLSLANG} -V --target-env vulkan1.2 -I${CMAKE_CURRENT_SOURCE_DIR}/shaders
            --vn ${var} --depfile ${out}.d -o ${out} ${src}
    DEPENDS ${src}
    DEPFILE ${out}.d
    COMMENT "glslang ${rel}"
    VERBATIM)
  list(APPEND SHADER_HEADERS ${out})
  string(APPEND SHADER_INCLUDES "#include \"${out}\"\n")
  string(APPEND SHADER_TABLE "    {\"${key}\", std::span<const std::uint32_t>(${var}, std::size(${var}))},\n")
endforeach()

# --- Slang shaders: every shaders/**/*.slang that declares a
# [shader("compute")] entry point is compiled to SPIR-V at build time and
# embedded like the GLSL ones, keyed by its path without extension
# ("trace/slang/traverse"); the other .slang files are modules they import.
# The compiler is the Slang library of the slangpy wheel in the project's
# virtual environment (tools/setup.sh), driven by tools/slang_compile.cpp:
# the wheel ships libslang-compiler and slang.h but no slangc.
set(SLANG_ROOT "" CACHE PATH
    "Directory with the Slang compiler library (libslang-compiler.so*) and include/slang.h (default: the slangpy package in ../.venv)")
if(NOT SLANG_ROOT)  # looked up again on every configure until found
  file(GLOB slang_roots LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/../.venv/lib/python3*/site-packages/slangpy)
  if(slang_roots)
    list(GET slang_roots 0 slang_root)
    get_filename_component(slang_root ${slang_root} ABSOLUTE)
    set(SLANG_ROOT ${slang_root} CACHE PATH "Directory with the Slang compiler library and include/slang.h" FORCE)
  endif()
endif()
file(GLOB SLANG_COMPILER_CANDIDATES ${SLANG_ROOT}/libslang-compiler.so*)
if(NOT SLANG_ROOT OR NOT SLANG_COMPILER_CANDIDATES OR NOT EXISTS ${SLANG_ROOT}/include/slang.h)
  message(FATAL_ERROR
    "Slang compiler library not found (SLANG_ROOT='${SLANG_ROOT}'): the Slang kernels are compiled with "
    "libslang-compiler.so and include/slang.h from the slangpy wheel in .venv. Run `make setup` "
    "(tools/setup.sh installs it), or point -DSLANG_ROOT at a directory holding both.")
endif()
list(GET SLANG_COMPILER_CANDIDATES 0 SLANG_COMPILER_LIBRARY)
add_executable(slang_compile tools/slang_compile.cpp tools/spirv_post_pass.cpp)
target_include_directories(slang_compile PRIVATE ${SLANG_ROOT}/include)
target_link_libraries(slang_compile PRIVATE ${SLANG_COMPILER_LIBRARY})
target_compile_options(slang_compile PRIVATE -Wall -Wextra)
# Runs from the build tree only: find the library (and the libslang-glslang /
# glsl-module libraries it loads beside itself) where the wheel put it.
set_target_properties(slang_compile PROPERTIES BUILD_RPATH ${SLANG_ROOT})

file(GLOB_RECURSE SLANG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.slang)
foreach(src ${SLANG_SOURCES})
  file(STRINGS ${src} entry_points REGEX "\\[shader\\(\"compute\"\\)\\]")
  if(NOT entry_points)
    continue()  # a module, compiled where it is imported
  endif()
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR}/shaders ${src})
  string(REGEX REPLACE "\\.slang$" "" key ${rel})
  string(MAKE_C_IDENTIFIER "spirv_${key}" var)
  set(out ${SPIRV_DIR}/${key}.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${SPIRV_DIR}/${rel}/..
    COMMAND slang_compile -I${CMAKE_CURRENT_SOURCE_DIR}/shaders --profile spirv_1_5
            --vn ${var} --depfile ${out}.d -o ${out} ${src}
    DEPENDS ${src} slang_compile
    DEPFILE ${out}.d
    COMMENT "slang ${rel}"
    VERBATIM)
  list(APPEND SHADER_HEADERS ${out})
  string(APPEND SHADER_INCLUDES "#include \"${out}\"\n")
  string(APPEND SHADER_TABLE "    {\"${key}\", std::span<const std::uint32_t>(${var}, std::size(${var}))},\n")
endforeach()

configure_file(src/device/embedded_shaders.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp @ONLY)

# --- Core library: everything in src/ except the CLI entry point and tests.
file(GLOB_RECURSE CORE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
list(FILTER CORE_SOURCES EXCLUDE REGEX "_test\\.cpp$")
list(FILTER CORE_SOURCES EXCLUDE REGEX "/src/cli/")
add_library(wbvh_core STATIC ${CORE_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp ${SHADER_HEADERS})
target_include_directories(wbvh_core PUBLIC src shaders)
target_link_libraries(wbvh_core PUBLIC Vulkan::Vulkan nlohmann_json::nlohmann_json embree Threads::Threads OpenSSL::Crypto)
# Same float results on host and device: no fused multiply-add contraction.
target_compile_options(wbvh_core PUBLIC -ffp-contract=off -Wall -Wextra)
# `make test-sanitize`: the core, wbvh and the tests (PUBLIC: everything that
# links the core) under AddressSanitizer and UndefinedBehaviorSanitizer, in a
# build folder of their own; any undefined behaviour ends the process.
option(WBVH_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(WBVH_SANITIZE)
  set(SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_compile_options(wbvh_core PUBLIC ${SANITIZE_FLAGS})
  target_link_options(wbvh_core PUBLIC ${SANITIZE_FLAGS})
endif()

file(GLOB CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
list(FILTER CLI_SOURCES EXCLUDE REGEX "_test\\.cpp$")
add_executable(wbvh ${CLI_SOURCES})
# Each command's file defines its own setup() in an anonymous namespace: never one unit.
set_target_properties(wbvh PROPERTIES UNITY_BUILD OFF)
target_link_libraries(wbvh PRIVATE wbvh_core CLI11::CLI11)

# --- Tests: every *_test.cpp (beside the code or in tests/) in one binary.
enable_testing()
file(GLOB_RECURSE TEST_SOURCES CONFIGURE_DEPENDS src/*_test.cpp tests/*_test.cpp)
add_executable(wbvh_tests ${TEST_SOURCES})
target_link_libraries(wbvh_tests PRIVATE wbvh_core GTest::gtest_main SPIRV-Tools-static)
target_include_directories(wbvh_tests PRIVATE ${SPIRV_HEADERS_INCLUDE_DIR})
target_compile_definitions(wbvh_tests PRIVATE WBVH_BINARY="$<TARGET_FILE:wbvh>"
                                              WBVH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
add_dependencies(wbvh_tests wbvh)
include(GoogleTest)
gtest_discover_tests(wbvh_tests DISCOVERY_TIMEOUT 60)
