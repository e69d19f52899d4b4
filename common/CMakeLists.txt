# cdhd_common: time, rotations, config helpers, real-time helpers, DDS layer.
cdhd_add_module(cdhd_common DEPS Eigen3::Eigen spdlog::spdlog yaml-cpp Threads::Threads
                                 fastrtps fastcdr cdhd_idl)
target_compile_definitions(cdhd_common PUBLIC CDHD_DEPLOY_DIR="${CDHD_DEPLOY_DIR}")
