# benchmarks: bench_*.cpp, each a Google Benchmark executable
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
list(FILTER bench_sources EXCLUDE REGEX "bench_features_pcl\\.cpp$")  # needs PCL, see below
list(FILTER bench_sources EXCLUDE REGEX "bench_runtime\\.cpp$")  # a plain program, see below
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE ISHOT_SHARED_DATA_DEFAULT="${ISHOT_SHARED_DATA}")
  target_link_libraries(${name} PRIVATE ishot::driver_io benchmark::benchmark)
  if(TARGET ishot::sim_sensor)
    target_link_libraries(${name} PRIVATE ishot::sim_sensor)
  endif()
  ishot_target_defaults(${name})
endforeach()

if(TARGET bench_neighbors)
  target_link_libraries(bench_neighbors PRIVATE ishot::localizer_features)
endif()

# Ours vs PCL, side by side (PCL is a reference only). OpenMP for PCL's header-only
# ISSKeypoint3D threads; the *OMP features come precompiled with OpenMP in libpcl_features.
if(PCL_FOUND AND ISHOT_PCL_CHECKS)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  add_executable(bench_features_pcl bench_features_pcl.cpp)
  target_include_directories(bench_features_pcl PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(bench_features_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(bench_features_pcl PRIVATE ${PCL_DEFINITIONS}
    ISHOT_SHARED_DATA_DEFAULT="${ISHOT_SHARED_DATA}")
  target_link_libraries(bench_features_pcl PRIVATE ishot::localizer_features CLI11::CLI11
                                                   ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)
  ishot_target_defaults(bench_features_pcl)
endif()

# bench_match: the matcher at paper scale, beside FAISS IndexFlatL2 and hnswlib when their Debian
# packages are installed (libfaiss-dev, libhnswlib-dev; optional, rows say "not installed").
if(TARGET bench_match)
  target_link_libraries(bench_match PRIVATE ishot::localizer_match)
  find_package(OpenMP QUIET COMPONENTS CXX)
  find_library(ISHOT_FAISS_LIBRARY faiss)
  find_package(BLAS QUIET)
  find_package(LAPACK QUIET)
  if(EXISTS /usr/include/faiss/IndexFlat.h AND ISHOT_FAISS_LIBRARY AND OpenMP_CXX_FOUND
     AND BLAS_FOUND AND LAPACK_FOUND)
    target_compile_definitions(bench_match PRIVATE ISHOT_HAVE_FAISS)
    target_link_libraries(bench_match PRIVATE ${ISHOT_FAISS_LIBRARY} OpenMP::OpenMP_CXX
                                              ${LAPACK_LIBRARIES} ${BLAS_LIBRARIES})
  else()
    message(STATUS "bench_match: FAISS not found (apt-get install libfaiss-dev)")
  endif()
  if(EXISTS /usr/include/hnswlib/hnswlib.h)
    target_compile_definitions(bench_match PRIVATE ISHOT_HAVE_HNSWLIB)
  else()
    message(STATUS "bench_match: hnswlib not found (apt-get install libhnswlib-dev)")
  endif()
endif()

# bench_runtime (fast replay vs the offline path, receive+assemble alone) and soak_runtime (live
# loopback for minutes; not in CI): plain programs printing tables (docs/runtime-bench.md).
if(TARGET ishot::runtime AND TARGET ishot::sim_sensor)
  foreach(name bench_runtime soak_runtime)
    add_executable(${name} ${name}.cpp)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE ishot::runtime ishot::workflow ishot::localizer_localize
                                          ishot::localizer_voting ishot::config ishot::sim_sensor)
    ishot_target_defaults(${name})
  endforeach()
endif()
