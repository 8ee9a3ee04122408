cmake_minimum_required(VERSION 3.20)
project(shearjam VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SHEARJAM_BUILD_TESTS "Build the test suite" ON)
option(SHEARJAM_BUILD_BENCH "Build the benchmarks" ON)
option(SHEARJAM_BUILD_APPS "Build the shearjam command" ON)

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)

# ---- the library: headers only -------------------------------------------------------------------
add_library(shearjam INTERFACE)
add_library(shearjam::shearjam ALIAS shearjam)
target_compile_features(shearjam INTERFACE cxx_std_20)
target_include_directories(shearjam INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/shearjam>)
target_link_libraries(shearjam INTERFACE Eigen3::Eigen Boost::boost)
# Bit-for-bit results: no fused multiply-add contraction that would differ between builds.
target_compile_options(shearjam INTERFACE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
# Speed only (no effect on results): every function starts on a 64-byte line, so that where a
# hot loop falls against the lines depends on its own function alone, not on the size of the
# code before it. Without it the disc pair loop ran 7 % slower at N = 1e4 after unrelated changes
# had moved it by 32 bytes (docs/performance.md, session 18).
target_compile_options(shearjam INTERFACE $<$<CXX_COMPILER_ID:GNU,Clang>:-falign-functions=64>)

# Project-internal warning flags (not exported to users).
add_library(shearjam_warnings INTERFACE)
target_compile_options(shearjam_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow>)

install(TARGETS shearjam EXPORT shearjamTargets)
install(DIRECTORY include/shearjam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY policies DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/shearjam)
install(EXPORT shearjamTargets NAMESPACE shearjam::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shearjam)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/shearjamConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/shearjamConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shearjam)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/shearjamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/shearjamConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/shearjamConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shearjam)

if(SHEARJAM_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(SHEARJAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SHEARJAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
