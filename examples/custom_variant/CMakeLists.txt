# A user's own project: compose a simulation variant that the shearjam app does not ship, against
# the installed package:  cmake -S . -B build -DCMAKE_PREFIX_PATH=<shearjam prefix>
cmake_minimum_required(VERSION 3.20)
project(custom_variant LANGUAGES CXX)
find_package(shearjam 0.1 REQUIRED)
add_executable(custom_variant main.cpp)
target_link_libraries(custom_variant PRIVATE shearjam::shearjam)
