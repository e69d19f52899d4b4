cdhd_add_module(cdhd_base DEPS Eigen3::Eigen spdlog::spdlog yaml-cpp Threads::Threads)
