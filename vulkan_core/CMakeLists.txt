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
# embedded in the binary, keyed by its path without extension ("bvh/morton");
# so are the trace kernels generated from the variant registry (below).
set(SPIRV_DIR ${CMAKE_CURRENT_BINARY_DIR}/spirv)
set(SHADER_HEADERS)
set(SHADER_TABLE "")
set(SHADER_INCLUDES "")
# wbvh_embed_shader(COMPILER SOURCE KEY [INCLUDE_DIR...] [DEFINES NAME=VALUE...]):
# COMPILER is glsl or slang.
function(wbvh_embed_shader compiler src key)
  cmake_parse_arguments(PARSE_ARGV 3 shader "" "" "DEFINES")
  string(MAKE_C_IDENTIFIER "spirv_${key}" var)
  set(out ${SPIRV_DIR}/${key}.h)
  get_filename_component(out_dir ${out} DIRECTORY)
  set(includes -I${CMAKE_CURRENT_SOURCE_DIR}/shaders)
  foreach(dir ${shader_UNPARSED_ARGUMENTS})
    list(APPEND includes -I${dir})
  endforeach()
  foreach(define ${shader_DEFINES})
    list(APPEND includes -D${define})
  endforeach()
  if(compiler STREQUAL "glsl")
    set(command ${GLSLANG} -V --target-env vulkan1.2 ${includes})
    set(depends ${src})
  else()
    set(command slang_compile ${includes} --profile spirv_1_5)
    set(depends ${src} slang_compile)
  endif()
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir}
    COMMAND ${command} --vn ${var} --depfile ${out}.d -o ${out} ${src}
    DEPENDS ${depends}
    DEPFILE ${out}.d
    COMMENT "${compiler} ${key}"
    VERBATIM)
  set(SHADER_HEADERS ${SHADER_HEADERS} ${out} PARENT_SCOPE)
  set(SHADER_INCLUDES "${SHADER_INCLUDES}#include \"${out}\"\n" PARENT_SCOPE)
  set(SHADER_TABLE "${SHADER_TABLE}    {\"${key}\", std::span<const std::uint32_t>(${var}, std::size(${var}))},\n"
      PARENT_SCOPE)
endfunction()

file(GLOB_RECURSE SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.comp)
foreach(src ${SHADER_SOURCES})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR}/shaders ${src})
  string(REGEX REPLACE "\\.comp$" "" key ${rel})
  wbvh_embed_shader(glsl ${src} ${key})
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
  wbvh_embed_shader(slang ${src} ${key})
endforeach()

# --- Trace kernels of the variant registry (src/params/variants.json): per
# variant with kernels, per language it has a file for, the kernels
# {traverse, single} x {-, _clock}, named by its "kernel" pattern
# (trace/[slang/]PATTERN[_clock]). Each is a generated stub around the
# language's kernel file (trace/traverse_kernel.glsl, ...), which includes
# `traversal_variant.glsl`: a generated file in the variant's own include
# directory naming its traversal, and the scheduler where the variant is
# driven by it (Slang: scheduler.slang imports the generated
# `traversal_variant` module, which imports the variant's).
set(VARIANTS_FILE ${CMAKE_CURRENT_SOURCE_DIR}/src/params/variants.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${VARIANTS_FILE})
file(READ ${VARIANTS_FILE} VARIANTS_JSON)
set(GENERATED_SHADERS ${CMAKE_CURRENT_BINARY_DIR}/generated_shaders)
set(STUB_NOTE "Generated by CMake from src/params/variants.json: do not edit.")
string(JSON variant_count LENGTH "${VARIANTS_JSON}" variants)
math(EXPR last_variant "${variant_count} - 1")
foreach(v RANGE ${last_variant})
  string(JSON name GET "${VARIANTS_JSON}" variants ${v} name)
  string(JSON pattern_type TYPE "${VARIANTS_JSON}" variants ${v} kernel)
  if(pattern_type STREQUAL "NULL")
    continue()  # a host backend
  endif()
  string(JSON pattern GET "${VARIANTS_JSON}" variants ${v} kernel)
  string(JSON scheduler GET "${VARIANTS_JSON}" variants ${v} scheduler)
  string(JSON language_count LENGTH "${VARIANTS_JSON}" variants ${v} kernels)
  if(language_count EQUAL 0)
    message(FATAL_ERROR "${VARIANTS_FILE}: ${name} has a kernel pattern but no kernel file in any language")
  endif()
  math(EXPR last_language "${language_count} - 1")
  foreach(l RANGE ${last_language})
    string(JSON language MEMBER "${VARIANTS_JSON}" variants ${v} kernels ${l})
    string(JSON file GET "${VARIANTS_JSON}" variants ${v} kernels ${language})
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/${file})
      message(FATAL_ERROR "${VARIANTS_FILE}: ${name}: no file shaders/${file} for ${language}")
    endif()
    set(include_dir ${GENERATED_SHADERS}/variants/${name}/${language})
    # The shaders' default stack entries: the registry's (none for a variant without a stack).
    string(JSON stack_default ERROR_VARIABLE no_stack GET "${VARIANTS_JSON}" variants ${v} stack default_entries
           ${language})
    set(defines)
    if(NOT no_stack)
      set(defines DEFINES WBVH_STACK_SIZE_DEFAULT=${stack_default})
    endif()
    if(language STREQUAL "glsl")
      set(variant_text "// ${STUB_NOTE}\n#include \"${file}\"\n")
      if(scheduler)
        string(APPEND variant_text "#include \"trace/scheduler.glsl\"\n")
      endif()
      file(CONFIGURE OUTPUT ${include_dir}/traversal_variant.glsl CONTENT "${variant_text}" @ONLY)
      set(key_dir trace)
      set(module_dirs)
    elseif(language STREQUAL "slang")
      get_filename_component(module ${file} NAME_WE)
      # Slang modules import what they use: scheduler.slang imports this one.
      if(NOT scheduler)
        message(FATAL_ERROR "${VARIANTS_FILE}: ${name}: a Slang traversal is driven by trace/slang/scheduler.slang")
      endif()
      set(variant_text "// ${STUB_NOTE}\n__exported import ${module};\n")
      file(CONFIGURE OUTPUT ${include_dir}/traversal_variant.slang CONTENT "${variant_text}" @ONLY)
      set(key_dir trace/slang)
      set(module_dirs ${CMAKE_CURRENT_SOURCE_DIR}/shaders/trace/slang)  # the stubs import its modules
    else()
      message(FATAL_ERROR "${VARIANTS_FILE}: ${name}: unknown language ${language} (glsl or slang)")
    endif()
    foreach(stage traverse single)
      foreach(clock "" "_clock")
        string(REPLACE "{stage}" ${stage} kernel ${pattern})
        set(key ${key_dir}/${kernel}${clock})
        if(language STREQUAL "glsl")
          set(stub "#version 460\n// ${STUB_NOTE}\n#extension GL_GOOGLE_include_directive : require\n")
          if(clock)
            string(APPEND stub "#extension GL_EXT_shader_realtime_clock : require\n#define WBVH_SHADER_CLOCK 1\n")
          endif()
          string(APPEND stub "#include \"trace/${stage}_kernel.glsl\"\n")
          set(stub_file ${GENERATED_SHADERS}/${key}.comp)
        else()
          if(clock)
            set(clock_type DeviceClock)
          else()
            set(clock_type NoClock)
          endif()
          set(stub "// ${STUB_NOTE}\nimport ${stage}_kernel;\n\n[shader(\"compute\")]\n")
          string(APPEND stub "[numthreads(WORKGROUP_X, WORKGROUP_Y, 1)]\n")
          string(APPEND stub "void main(uint local_index: SV_GroupIndex, uint3 workgroup_id: SV_GroupID) {\n")
          string(APPEND stub "  ${stage}_kernel_main<${clock_type}>(local_index, workgroup_id.x);\n}\n")
          set(stub_file ${GENERATED_SHADERS}/${key}.slang)
        endif()
        file(CONFIGURE OUTPUT ${stub_file} CONTENT "${stub}" @ONLY)
        # The single kernel hands rays, hits, paths and the image between
        # workgroups: coherent there only, in both languages (GLSL's
        # single_kernel.glsl defines TRACE_COHERENT; a Slang module is declared
        # once, so its stub defines it for the modules it imports).
        set(stage_defines ${defines})
        if(language STREQUAL "slang" AND stage STREQUAL "single")
          if(NOT stage_defines)
            set(stage_defines DEFINES)
          endif()
          list(APPEND stage_defines WBVH_SINGLE_KERNEL=1)
        endif()
        wbvh_embed_shader(${language} ${stub_file} ${key} ${include_dir} ${module_dirs} ${stage_defines})
      endforeach()
    endforeach()
  endforeach()
endforeach()
# The core parses the same declaration (params/variants.cpp).
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/variants_declaration.cpp
     CONTENT "// ${STUB_NOTE}\nnamespace wbvh {\nextern const char kVariantsDeclaration[];\nconst char kVariantsDeclaration[] = R\"wbvh_json(@VARIANTS_JSON@)wbvh_json\";\n}  // namespace wbvh\n"
     @ONLY)

configure_file(src/device/embedded_shaders.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp @ONLY)

# --- The core's stages, one library each (src/FOLDER/*.cpp, tests left out), linked
# one way: a stage may include the headers of the stages it names and of theirs, nothing
# else. tools/include_graph.py reads these declarations and fails the build (the
# stage_graph target) on an include no declaration allows, or on a cycle.
set(WBVH_STAGE_TARGETS)
# wbvh_stage(NAME [STAGES...] [LIBRARIES lib...] [SOURCES generated...])
function(wbvh_stage name)
  cmake_parse_arguments(PARSE_ARGV 1 stage "" "" "LIBRARIES;SOURCES")
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS src/${name}/*.cpp)
  list(FILTER sources EXCLUDE REGEX "_test\\.cpp$")
  set(target wbvh_${name})
  list(TRANSFORM stage_UNPARSED_ARGUMENTS PREPEND wbvh_ OUTPUT_VARIABLE stages)
  if(sources OR stage_SOURCES)
    add_library(${target} STATIC ${sources} ${stage_SOURCES})
    target_link_libraries(${target} PUBLIC ${stages} ${stage_LIBRARIES})
    add_dependencies(${target} stage_graph)
  else()
    add_library(${target} INTERFACE)
    target_link_libraries(${target} INTERFACE ${stages} ${stage_LIBRARIES})
  endif()
  set(WBVH_STAGE_TARGETS ${WBVH_STAGE_TARGETS} ${target} PARENT_SCOPE)
endfunction()

find_package(Python3 REQUIRED COMPONENTS Interpreter)
file(GLOB_RECURSE STAGE_SOURCES CONFIGURE_DEPENDS src/*.h src/*.cpp)
set(STAGE_GRAPH_STAMP ${CMAKE_CURRENT_BINARY_DIR}/stage_graph.ok)
add_custom_command(
  OUTPUT ${STAGE_GRAPH_STAMP}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/../tools/include_graph.py --check
  COMMAND ${CMAKE_COMMAND} -E touch ${STAGE_GRAPH_STAMP}
  DEPENDS ${STAGE_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt ${CMAKE_CURRENT_SOURCE_DIR}/../tools/include_graph.py
  COMMENT "stage graph: includes follow the declared stages"
  VERBATIM)
add_custom_target(stage_graph DEPENDS ${STAGE_GRAPH_STAMP})

add_library(wbvh_common INTERFACE)
target_include_directories(wbvh_common INTERFACE src shaders)
target_link_libraries(wbvh_common INTERFACE nlohmann_json::nlohmann_json)
# Same float results on host and device: no fused multiply-add contraction.
target_compile_options(wbvh_common INTERFACE -ffp-contract=off -Wall -Wextra)
# `make test-core`: the core, wbvh and the tests (everything that links the stages)
# under AddressSanitizer and UndefinedBehaviorSanitizer, in a build folder of their
# own; any undefined behaviour ends the process.
option(WBVH_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(WBVH_SANITIZE)
  set(SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_compile_options(wbvh_common INTERFACE ${SANITIZE_FLAGS})
  target_link_options(wbvh_common INTERFACE ${SANITIZE_FLAGS})
endif()
wbvh_stage(device common LIBRARIES Vulkan::Vulkan Threads::Threads
           SOURCES ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp ${SHADER_HEADERS})
wbvh_stage(scene common LIBRARIES OpenSSL::Crypto)
wbvh_stage(params device SOURCES ${CMAKE_CURRENT_BINARY_DIR}/variants_declaration.cpp)
wbvh_stage(bvh params LIBRARIES embree)
wbvh_stage(nodes bvh)
wbvh_stage(trace nodes scene LIBRARIES embree)
wbvh_stage(measure trace)
# Everything but the command line, for the tests.
add_library(wbvh_core INTERFACE)
target_link_libraries(wbvh_core INTERFACE ${WBVH_STAGE_TARGETS})

file(GLOB CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
list(FILTER CLI_SOURCES EXCLUDE REGEX "_test\\.cpp$")
add_executable(wbvh ${CLI_SOURCES})
# A unity build (make test-core's) compiles the core library in a few large units. The
# command files (each its own setup()) and the test files (each its own fixtures) define
# the same names in anonymous namespaces: they stay one unit per file.
set_target_properties(wbvh PROPERTIES UNITY_BUILD OFF)
target_link_libraries(wbvh PRIVATE wbvh_measure CLI11::CLI11)

# --- Tests: every *_test.cpp (beside the code or in tests/) in one binary.
enable_testing()
file(GLOB_RECURSE TEST_SOURCES CONFIGURE_DEPENDS src/*_test.cpp tests/*_test.cpp)
add_executable(wbvh_tests ${TEST_SOURCES})
set_target_properties(wbvh_tests PROPERTIES UNITY_BUILD OFF)
target_link_libraries(wbvh_tests PRIVATE wbvh_core GTest::gtest SPIRV-Tools-static)
target_include_directories(wbvh_tests PRIVATE ${SPIRV_HEADERS_INCLUDE_DIR})
target_compile_definitions(wbvh_tests PRIVATE WBVH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
include(GoogleTest)
gtest_discover_tests(wbvh_tests DISCOVERY_TIMEOUT 60)
