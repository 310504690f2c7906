cmake_minimum_required(VERSION 3.18)
project(wcmps LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

option(WCMPS_OPENMP "Build the core with OpenMP" ON)
option(WCMPS_SANITIZE "Build with AddressSanitizer + UBSan" OFF)
# A local `pip install .` builds for the machine it runs on (AVX2/FMA where present);
# set -DWCMPS_NATIVE=OFF (pip: --config-settings=cmake.define.WCMPS_NATIVE=OFF) for a
# portable wheel.
option(WCMPS_NATIVE "Optimise for the build machine (-march=native)" ON)

# pybind11 3.x needs the Python components found first with CMake < 3.27.
find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(_core
  csrc/bindings/module.cpp
  csrc/bindings/bind_solver.cpp
  csrc/bindings/bind_operators.cpp)
target_include_directories(_core PRIVATE csrc)

# Floating-point relevant compile options (GCC/Clang). -fno-math-errno: std::sqrt need not
# set errno, so the vectorised neighbour loops use the vector square root throughout; the
# core never reads errno. Without it, the pair loops cost up to 2.3x more per particle-step
# once particles leave their initial lattice (measured: benchmarks/performance, the
# `developed` block). It changes which code the vectoriser emits, hence the last bits of
# the results, so it is part of the core hash below.
set(WCMPS_FP_OPTIONS -O3 -fopenmp-simd -fno-math-errno)

# Hash of the numerical core's sources and its floating-point options, so stored results
# can tell which core made them (results are marked stale when it changes; the binary
# itself differs per machine). The // comments are stripped first (whole comment lines with
# their line break, then trailing comments and trailing blanks), so editing a comment does
# not make every stored result stale; the core has no // inside string literals and no
# /* */ comments (tests/test_core_hash.py checks both and recomputes the hash).
file(GLOB WCMPS_CORE_HEADERS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/csrc/core/*.hpp")
list(SORT WCMPS_CORE_HEADERS)
set(WCMPS_CORE_TEXT "")
foreach(f IN LISTS WCMPS_CORE_HEADERS)
  file(READ "${f}" _txt)
  string(REGEX REPLACE "\n[ \t]*//[^\n]*" "" _txt "${_txt}")
  string(REGEX REPLACE "//[^\n]*" "" _txt "${_txt}")
  string(REGEX REPLACE "[ \t]+\n" "\n" _txt "${_txt}")
  string(APPEND WCMPS_CORE_TEXT "${_txt}")
endforeach()
string(APPEND WCMPS_CORE_TEXT "${WCMPS_FP_OPTIONS}")
string(SHA256 WCMPS_CORE_HASH "${WCMPS_CORE_TEXT}")
target_compile_definitions(_core PRIVATE WCMPS_CORE_HASH="${WCMPS_CORE_HASH}")

if(WCMPS_OPENMP)
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(_core PRIVATE OpenMP::OpenMP_CXX)
    target_compile_definitions(_core PRIVATE WCMPS_HAVE_OPENMP=1)
  else()
    message(WARNING "OpenMP not found: building the serial core")
  endif()
endif()

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # -fopenmp-simd: honour `omp simd` (the vectorised neighbour loops) even without OpenMP
  target_compile_options(_core PRIVATE -Wall -Wextra ${WCMPS_FP_OPTIONS})
  if(WCMPS_NATIVE AND NOT WCMPS_SANITIZE)
    include(CheckCXXCompilerFlag)
    check_cxx_compiler_flag(-march=native WCMPS_HAS_MARCH_NATIVE)
    if(WCMPS_HAS_MARCH_NATIVE)
      target_compile_options(_core PRIVATE -march=native)
    endif()
  endif()
  if(WCMPS_SANITIZE)
    target_compile_options(_core PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer -O1 -g)
    target_link_options(_core PRIVATE -fsanitize=address,undefined)
  endif()
endif()

install(TARGETS _core LIBRARY DESTINATION wcmps)
