# A downstream project using an installed spherecal, exactly as an embedder would.
cmake_minimum_required(VERSION 3.16)
project(spherecal_embed_example LANGUAGES C CXX)  # C: Debian's VTK config needs it
set(CMAKE_CXX_STANDARD 17)
find_package(spherecal 0.1 REQUIRED)
add_executable(embed_example main.cpp)
target_link_libraries(embed_example PRIVATE spherecal::spherecal spherecal::filters)
