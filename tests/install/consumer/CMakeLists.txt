# A program outside the ddem tree that uses an installed ddem through its CMake package:
#   cmake -S tests/install/consumer -B B -DCMAKE_PREFIX_PATH=PREFIX && cmake --build B
# Run by the install_consumer test (tests/install/test_install.py).
cmake_minimum_required(VERSION 3.20)
project(ddem_consumer LANGUAGES CXX)

find_package(ddem 0.1 CONFIG REQUIRED)
message(STATUS "ddem ${ddem_VERSION} (git ${ddem_GIT_DESCRIBE}) from ${ddem_DIR}")

add_executable(ddem_consumer main.cpp)
target_link_libraries(ddem_consumer PRIVATE ddem::ddem)
