cmake_minimum_required(VERSION 3.22)
project(cdhd VERSION 0.1.0 LANGUAGES CXX)

# 7-DOF cable-driven haptic device stack: device model, DDS layer, master process.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CDHD_WERROR "Treat warnings as errors" OFF)
option(CDHD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CDHD_BUILD_TESTS "Build tests and benchmarks" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
if(CDHD_WERROR)
  add_compile_options(-Werror)
endif()
if(CDHD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)

include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/CdhdModule.cmake)
set(CDHD_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
include(GNUInstallDirs)

# The shipped files (configs, XML profiles, tools) are found at run time as
# <executable>/../share/cdhd (common/deploy_paths.hpp): the build tree links build/share/cdhd
# to deploy/, an install copies them to <prefix>/share/cdhd.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/deploy ${CMAKE_BINARY_DIR}/share/cdhd SYMBOLIC)
install(DIRECTORY deploy/configs deploy/dds deploy/master deploy/tools deploy/security
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd USE_SOURCE_PERMISSIONS)

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(device)
add_subdirectory(master)
add_subdirectory(remote)

if(CDHD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
