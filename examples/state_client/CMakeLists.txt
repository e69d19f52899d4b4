# A state-command client, built against the installed cdhd SDK:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<cdhd prefix> && cmake --build build
cmake_minimum_required(VERSION 3.22)
project(cdhd_state_client LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(cdhd 0.4 REQUIRED)
add_executable(state_client main.cpp)
target_link_libraries(state_client PRIVATE cdhd::dds CLI11::CLI11)
# The SDK's Fast DDS profiles, for a binary that does not live beside <prefix>/share/cdhd.
target_compile_definitions(state_client PRIVATE CDHD_SDK_PROFILES_FILE="${CDHD_PROFILES_FILE}")
