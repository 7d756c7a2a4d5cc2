# A downstream project that uses a spherecal class template on a point type the library is not
# compiled for, without PCL_NO_PRECOMPILE: its build must fail with the message naming the fix
# (tests/embed_sample.cmake), not link with undefined references.
cmake_minimum_required(VERSION 3.16)
project(spherecal_embed_unsupported LANGUAGES C CXX)  # C: Debian's VTK config needs it
set(CMAKE_CXX_STANDARD 17)
find_package(spherecal 0.1 REQUIRED)
add_executable(unsupported_point_type main.cpp)
target_link_libraries(unsupported_point_type PRIVATE spherecal::spherecal spherecal::filters)
