# libFuzzer targets for the core's file readers (PLY scenes, views JSON), built
# apart from the core (clang; no Vulkan or Embree needed): `make fuzz` runs
# them (fuzz/run.sh). Each links just the reader's sources.
cmake_minimum_required(VERSION 3.25)
project(widebvh_fuzz LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (-fsanitize=fuzzer), got ${CMAKE_CXX_COMPILER_ID}")
endif()

find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED)
set(SRC ${CMAKE_CURRENT_SOURCE_DIR}/../src)
set(FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(-g -O1 -ffp-contract=off ${FUZZ_FLAGS})
add_link_options(${FUZZ_FLAGS})

add_executable(ply_fuzz ply_fuzz.cpp ${SRC}/scene/ply.cpp ${SRC}/scene/sha256.cpp)
target_include_directories(ply_fuzz PRIVATE ${SRC} ${SRC}/../shaders)
target_link_libraries(ply_fuzz PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto)

add_executable(views_fuzz views_fuzz.cpp ${SRC}/scene/views.cpp)
target_include_directories(views_fuzz PRIVATE ${SRC})
target_link_libraries(views_fuzz PRIVATE nlohmann_json::nlohmann_json)
