cmake_minimum_required(VERSION 3.22)
project(cdhd VERSION 0.4.0 LANGUAGES CXX)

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
  # Every target links the interposed sized delete that keeps Fast DDS's own
  # new-delete-type-mismatch out of the reports (tests/sanitizer/vendor_sized_delete.cpp);
  # the suppressions of the other vendor reports are set on every test (tests/CMakeLists.txt,
  # deploy/test_sanitize.sh).
  # An object library: its definitions are linked into every target (a static archive's
  # member would be dropped, nothing of ours refers to it).
  add_library(cdhd_sanitizer_vendor OBJECT tests/sanitizer/vendor_sized_delete.cpp)
  link_libraries($<BUILD_INTERFACE:cdhd_sanitizer_vendor>)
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

# The project version, one place: the generated header <cdhd/common/version_config.hpp>
# behind cdhd/common/version.hpp (--version on every binary, "version" in every summary).
set(CDHD_GENERATED_INCLUDE_DIR ${CMAKE_BINARY_DIR}/generated/include)
configure_file(cmake/version_config.hpp.in
               ${CDHD_GENERATED_INCLUDE_DIR}/cdhd/common/version_config.hpp @ONLY)
target_include_directories(cdhd_base PUBLIC $<BUILD_INTERFACE:${CDHD_GENERATED_INCLUDE_DIR}>)
install(FILES ${CDHD_GENERATED_INCLUDE_DIR}/cdhd/common/version_config.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cdhd/common)

# The SDK (docs/sdk.md): libraries, public headers, generated IDL headers, the package
# config (find_package(cdhd): cdhd::base, cdhd::idl, cdhd::dds, cdhd::device, cdhd::master,
# cdhd::remote) and a pkg-config file. The libraries are static unless BUILD_SHARED_LIBS.
cdhd_install_library(cdhd_base base ${CMAKE_CURRENT_SOURCE_DIR}/common/base/include)
cdhd_install_library(cdhd_idl idl)
cdhd_install_library(cdhd_dds dds ${CMAKE_CURRENT_SOURCE_DIR}/common/dds/include)
cdhd_install_library(cdhd_device device ${CMAKE_CURRENT_SOURCE_DIR}/device/include)
cdhd_install_library(cdhd_master master ${CMAKE_CURRENT_SOURCE_DIR}/master/include)
cdhd_install_library(cdhd_remote remote ${CMAKE_CURRENT_SOURCE_DIR}/remote/include)
install(DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/idl/generated/cdhd/idl
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cdhd FILES_MATCHING PATTERN "*.h")
install(FILES LICENSE CHANGELOG.md DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
install(DIRECTORY examples DESTINATION ${CMAKE_INSTALL_DOCDIR})

include(CMakePackageConfigHelpers)
set(CDHD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/cdhd)
install(EXPORT cdhdTargets NAMESPACE cdhd:: DESTINATION ${CDHD_CMAKE_DIR})
configure_package_config_file(cmake/cdhdConfig.cmake.in ${CMAKE_BINARY_DIR}/cdhdConfig.cmake
                              INSTALL_DESTINATION ${CDHD_CMAKE_DIR}
                              PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cdhdConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cdhdConfig.cmake ${CMAKE_BINARY_DIR}/cdhdConfigVersion.cmake
        DESTINATION ${CDHD_CMAKE_DIR})
file(RELATIVE_PATH CDHD_PC_TO_PREFIX /root/${CMAKE_INSTALL_LIBDIR}/pkgconfig /root)
configure_file(cmake/cdhd.pc.in ${CMAKE_BINARY_DIR}/cdhd.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/cdhd.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

if(CDHD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
