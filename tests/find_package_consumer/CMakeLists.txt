# A separate project that uses an installed crane_servo through find_package().
cmake_minimum_required(VERSION 3.16)
project(crane_servo_consumer LANGUAGES CXX)

find_package(crane_servo 0.1 REQUIRED)

add_executable(crane_servo_consumer main.cpp)
target_link_libraries(crane_servo_consumer PRIVATE crane_servo::servo crane_servo::crane_servo_static)
target_compile_options(crane_servo_consumer PRIVATE -Wall -Wextra -Wpedantic -Werror)
