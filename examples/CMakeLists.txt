# The examples, built against an installed pm_axis: cmake -S examples -B build -DCMAKE_PREFIX_PATH=PREFIX
# (-DPMX_SANITIZE=ON: AddressSanitizer and UndefinedBehaviorSanitizer).
cmake_minimum_required(VERSION 3.16)
project(pm_axis_examples C CXX)
set(CMAKE_C_STANDARD 11)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
option(PMX_SANITIZE "build with ASan and UBSan" OFF)

find_package(pm_axis REQUIRED)

add_compile_options(-Wall -Wextra -Werror)
if(PMX_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_executable(closed_loop c/closed_loop.c)
target_link_libraries(closed_loop PRIVATE pm_axis::pm_axis)
add_executable(closed_loop_cpp cpp/closed_loop.cpp)
target_link_libraries(closed_loop_cpp PRIVATE pm_axis::pm_axis)
add_executable(runner c/runner.c)
target_link_libraries(runner PRIVATE pm_axis::pm_axis m)
add_executable(runner_cpp cpp/runner.cpp)
target_link_libraries(runner_cpp PRIVATE pm_axis::pm_axis)
# A runner driver as a shared library for pm_axis.NativeIO (examples/driver/sim_driver.c).
add_library(pmx_driver_sim SHARED driver/sim_driver.c)
target_link_libraries(pmx_driver_sim PRIVATE pm_axis::pm_axis)
