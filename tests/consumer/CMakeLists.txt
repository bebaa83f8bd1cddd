# A project outside motiondb's tree that uses the installed package, as a downstream user would.
cmake_minimum_required(VERSION 3.16)
project(motiondb_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(motiondb 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE motiondb::motiondb)
