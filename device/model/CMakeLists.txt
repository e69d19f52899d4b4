# cdhd_model: the device's mathematics (docs/model.md, docs/workspace.md) and the Device
# contract every backend implements. On the real-time base only: no drives, no simulator.
cdhd_add_module(cdhd_model DEPS cdhd_base Eigen3::Eigen yaml-cpp)

# GCC 12 at -O2 reports a false maybe-uninitialized inside Eigen's fixed-size Householder
# products (TriangularMatrixVector.h); -O3 (Release) does not. Silence it for this file only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/model.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
