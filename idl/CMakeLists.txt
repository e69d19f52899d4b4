# cdhd_idl: DDS types, generated at build time by fastddsgen into the build tree (never
# committed). Consumers include <cdhd/idl/haptic.h>, <cdhd/idl/hapticPubSubTypes.h>, ...
find_program(FASTDDSGEN_EXECUTABLE fastddsgen REQUIRED)

set(CDHD_IDL_FILES common haptic robot device node)
set(CDHD_IDL_GEN_ROOT ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(CDHD_IDL_GEN_DIR ${CDHD_IDL_GEN_ROOT}/cdhd/idl)

set(idl_sources)
set(idl_outputs)
foreach(stem ${CDHD_IDL_FILES})
  list(APPEND idl_sources ${CMAKE_CURRENT_SOURCE_DIR}/${stem}.idl)
  list(APPEND idl_outputs
       ${CDHD_IDL_GEN_DIR}/${stem}.cxx ${CDHD_IDL_GEN_DIR}/${stem}.h
       ${CDHD_IDL_GEN_DIR}/${stem}PubSubTypes.cxx ${CDHD_IDL_GEN_DIR}/${stem}PubSubTypes.h)
endforeach()

# One fastddsgen run for all files (the JVM start-up dominates its run time).
add_custom_command(
  OUTPUT ${idl_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CDHD_IDL_GEN_DIR}
  COMMAND ${FASTDDSGEN_EXECUTABLE} -replace -d ${CDHD_IDL_GEN_DIR}
          -I ${CMAKE_CURRENT_SOURCE_DIR} ${idl_sources}
  DEPENDS ${idl_sources}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "fastddsgen: generating C++ for ${CDHD_IDL_FILES}"
  VERBATIM)

# The member names of every IDL struct in order (idl_fields.py), against which the DDS layer
# static_asserts the field lists of common/base's msg_fields.hpp.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(CDHD_IDL_FIELDS_HEADER ${CDHD_IDL_GEN_DIR}/idl_fields.hpp)
add_custom_command(
  OUTPUT ${CDHD_IDL_FIELDS_HEADER}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CDHD_IDL_GEN_DIR}
  COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/idl_fields.py ${CDHD_IDL_FIELDS_HEADER}
          ${idl_sources}
  DEPENDS ${idl_sources} ${CMAKE_CURRENT_SOURCE_DIR}/idl_fields.py
  COMMENT "idl_fields.py: member names of the IDL structs"
  VERBATIM)

set(idl_cxx ${idl_outputs})
list(FILTER idl_cxx INCLUDE REGEX "\\.cxx$")
add_library(cdhd_idl ${idl_outputs} ${CDHD_IDL_FIELDS_HEADER})
# Generated code is not ours to fix: compile it without warnings instead of loosening the
# project flags, and expose its headers as system headers.
set_source_files_properties(${idl_cxx} PROPERTIES COMPILE_OPTIONS "-w")
target_include_directories(cdhd_idl SYSTEM PUBLIC $<BUILD_INTERFACE:${CDHD_IDL_GEN_ROOT}>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(cdhd_idl PUBLIC fastrtps fastcdr)
set_target_properties(cdhd_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
