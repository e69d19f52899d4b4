# cdhd_add_module(<target> DEPS <libs...>)
# One library per top-level folder: sources from src/*.cpp, headers under include/.
# A folder without sources yet becomes an INTERFACE library. Headers are found in the source
# tree when building and under <prefix>/include once installed (cdhd_install_library).
function(cdhd_add_module target)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  set(include_dirs $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(sources)
    add_library(${target} ${sources})
    target_include_directories(${target} PUBLIC ${include_dirs})
    target_link_libraries(${target} PUBLIC ${ARG_DEPS})
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${include_dirs})
    target_link_libraries(${target} INTERFACE ${ARG_DEPS})
  endif()
endfunction()

# cdhd_install_library(<target> <export name> [<public include dir>]): installs the library
# into the SDK's export set (cdhdTargets) as cdhd::<export name>, with the headers of the
# include dir (top-level CMakeLists.txt, cmake/cdhdConfig.cmake.in).
function(cdhd_install_library target export_name)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name})
  install(TARGETS ${target} EXPORT cdhdTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  if(ARGC GREATER 2)
    install(DIRECTORY ${ARGV2}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endfunction()
