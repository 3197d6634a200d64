cmake_minimum_required(VERSION 3.25)
project(ishot VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ISHOT_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (CI)" OFF)
option(ISHOT_NATIVE "Compile with -march=native" OFF)
option(ISHOT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(ISHOT_TSAN "Build with ThreadSanitizer (the runtime's threads; not with ISHOT_SANITIZE)" OFF)
option(ISHOT_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(ISHOT_BUILD_TESTS "Build the test suite" ON)
option(ISHOT_BUILD_BENCH "Build the benchmarks" ON)
option(ISHOT_PYTHON "Build the Python module (import ishot) when pybind11 and numpy are there" ON)
set(ISHOT_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the shared real data (real/, real-scans/); tests skip when absent")

# The Python module links the static libraries into a shared object.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(cmake/IshotTarget.cmake)
include(cmake/IshotVersion.cmake)

find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
# The k-d tree of localizer/features when present (found here: the package config needs it too).
find_package(nanoflann QUIET)

# PCL is a reference only (tests/pcl cross-checks and bench/bench_features_pcl), never a product
# dependency: no library links it, and its include/link flags stay on those targets.
option(ISHOT_PCL_CHECKS "Build the PCL cross-checks and the PCL bench when PCL is installed" ON)
if(ISHOT_PCL_CHECKS)
  # features pulls in pcl_2d, whose optional VTK fails to configure on Debian 12 (VTK::mpi wants
  # MPI::MPI_C); none of our PCL components needs VTK, so PCL does not look for it.
  set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
  find_package(PCL 1.12 QUIET COMPONENTS common kdtree search features keypoints filters)
  unset(CMAKE_DISABLE_FIND_PACKAGE_VTK)
  if(NOT PCL_FOUND)
    message(STATUS "PCL >= 1.12 not found: the PCL cross-checks and the PCL bench are skipped "
                   "(apt-get install libpcl-dev)")
  endif()
endif()

if(ISHOT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  # GCC 12 with sanitizers at -O2 reports false -Wmaybe-uninitialized inside Boost.Optional
  # (property_tree's translator); the plain build keeps the warning as an error.
  add_compile_options(-Wno-maybe-uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ISHOT_TSAN)
  if(ISHOT_SANITIZE)
    message(FATAL_ERROR "ISHOT_TSAN and ISHOT_SANITIZE cannot be combined (one sanitizer runtime)")
  endif()
  # -Wno-tsan: Boost.Asio uses std::atomic_thread_fence, which TSan does not model (GCC warns);
  # our own code has no fences.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-maybe-uninitialized -Wno-tsan)
  add_link_options(-fsanitize=thread)
endif()
if(ISHOT_FUZZ)
  # Coverage instrumentation for every library; the fuzz executables add -fsanitize=fuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ISHOT_NATIVE)
  add_compile_options(-march=native)
endif()

add_subdirectory(platform)
add_subdirectory(driver)
add_subdirectory(report)
add_subdirectory(calib)
add_subdirectory(config)
add_subdirectory(sim)
add_subdirectory(localizer)
add_subdirectory(pipeline)
add_subdirectory(workflow)
add_subdirectory(runtime)
add_subdirectory(tools)
if(ISHOT_PYTHON)
  add_subdirectory(python)
endif()
include(cmake/IshotPackage.cmake)

if(ISHOT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(ISHOT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(ISHOT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
