# A program outside the project, built against an installed ishot (tests/package/check.sh):
# find_package finds the package, ishot::ishot brings every library, its headers and its
# dependencies.
cmake_minimum_required(VERSION 3.25)
project(ishot_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(ishot 0.1 CONFIG REQUIRED)
add_executable(ishot_consumer main.cpp)
target_link_libraries(ishot_consumer PRIVATE ishot::ishot)
