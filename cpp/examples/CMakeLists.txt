# A program that embeds the contourlab core, built against the installed package:
#   cmake -S cpp/examples -B build-example -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.18)
project(contourlab_example LANGUAGES CXX)

find_package(contourlab REQUIRED)

add_executable(paper_circle paper_circle.cpp)
target_link_libraries(paper_circle PRIVATE contourlab::core)
