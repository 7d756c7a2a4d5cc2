# Speed benchmarks: each bench/bench_<name>.cpp is a Google Benchmark executable.
# Accuracy benchmarks: each bench/accuracy/<name>.cpp is a plain executable printing tables.
# Figures and the commands that produced them: bench/README.md.
find_package(benchmark REQUIRED)
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS _benches)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE spherecal benchmark::benchmark)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endforeach()
file(GLOB _acc CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/accuracy/*.cpp)
foreach(src IN LISTS _acc)
  get_filename_component(name ${src} NAME_WE)
  add_executable(accuracy_${name} ${src})
  target_link_libraries(accuracy_${name} PRIVATE spherecal)
endforeach()
