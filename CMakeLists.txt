cmake_minimum_required(VERSION 3.18)
# One version for the module, its wheels and the add-on: the add-on's manifest
# (docs/PACKAGING.md, "Version").
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/addon/halfjoint_fatigue/blender_manifest.toml
     HALFJOINT_VERSION_LINE REGEX "^version = \"[0-9]+\\.[0-9]+\\.[0-9]+\"")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" HALFJOINT_VERSION "${HALFJOINT_VERSION_LINE}")
if(NOT HALFJOINT_VERSION)
  message(FATAL_ERROR "no 'version = \"X.Y.Z\"' line in addon/halfjoint_fatigue/blender_manifest.toml")
endif()
project(halfjoint VERSION ${HALFJOINT_VERSION} LANGUAGES CXX)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_CURRENT_SOURCE_DIR}/addon/halfjoint_fatigue/blender_manifest.toml)

# halfjoint: joint-level fatigue model (Rodriguez, Boulic & Meziat) as a C++ core,
# a thin pybind11 module and a Blender add-on. See README.md and docs/MODEL.md.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HALFJOINT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HALFJOINT_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
option(HALFJOINT_BUILD_PYTHON "Build the pybind11 module 'halfjoint'" ON)
option(HALFJOINT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HALFJOINT_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only; ASan+UBSan)" OFF)

if(HALFJOINT_SANITIZE)
  # Sanitizer builds exist to run the native tests; -fno-sanitize-recover turns every
  # UBSan report into a failing test instead of a line in a log nobody reads.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -O1 -g)
  add_link_options(-fsanitize=address,undefined)
endif()

if(HALFJOINT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HALFJOINT_FUZZ needs clang (libFuzzer): configure with "
                        "CXX=clang++ (scripts/fuzz.sh does)")
  endif()
  # The whole core is instrumented for coverage (fuzzer-no-link) and checked by ASan and
  # UBSan; the harnesses link libFuzzer's main (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

add_compile_options(-Wall -Wextra -Wpedantic)

# No version in find_package: Eigen's config accepts only its own major version, so
# "3.3" would reject Eigen 5 (Debian sid). The minimum is checked here instead.
find_package(Eigen3 REQUIRED NO_MODULE)
if(Eigen3_VERSION VERSION_LESS 3.3)
  message(FATAL_ERROR "halfjoint needs Eigen 3.3 or newer, found ${Eigen3_VERSION}")
endif()

add_subdirectory(native)

if(HALFJOINT_BUILD_PYTHON)
  add_subdirectory(bindings/python)
endif()

if(HALFJOINT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/native)
endif()

if(HALFJOINT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(HALFJOINT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
