# A project outside bodyshape's tree that uses the installed package:
#   cmake -S examples/cpp-consumer -B build-consumer -DCMAKE_PREFIX_PATH=<install prefix>
#   cmake --build build-consumer
#   build-consumer/fit_height MODEL.npz SCAN.ply LANDMARKS.json
cmake_minimum_required(VERSION 3.25)
project(bodyshape_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(bodyshape 0.1 REQUIRED)

add_executable(fit_height main.cpp)
target_link_libraries(fit_height PRIVATE bodyshape::bodyshape)
