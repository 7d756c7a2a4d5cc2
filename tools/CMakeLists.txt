file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(_pcl_code ${_src})
list(FILTER _pcl_code INCLUDE REGEX "/pcl_[a-z_]*_code\\.cpp$")
if(SPHERECAL_SANITIZE OR SPHERECAL_FUZZ)
  # The instrumented builds test our code, not start-up: they take PCL's templates from PCL's
  # libraries, as the library's embedders do, instead of compiling them again under the
  # sanitizers (134 s of CPU under clang ASan, 2026-12-24).
  list(REMOVE_ITEM _src ${_pcl_code})
endif()
# PCL's own template code: g++ 12 reads pcl::SampleConsensusModelLine::optimizeModelCoefficients'
# covariance matrix as maybe uninitialised (computeCovarianceMatrix leaves it untouched for
# empty indices, which compute3DCentroid has excluded just before); silenced there only.
set_source_files_properties(${_pcl_code} PROPERTIES
  COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
add_executable(spherecal_cli ${_src})
set_target_properties(spherecal_cli PROPERTIES OUTPUT_NAME spherecal)
target_link_libraries(spherecal_cli PRIVATE spherecal spherecal_sim spherecal_planning CLI11::CLI11 nlohmann_json::nlohmann_json)
if(SPHERECAL_UNITY)
  # The subcommands as unity batches (CLI11 and the library's headers parsed once per batch);
  # the PCL instantiation files stay alone, each a long compile of its own.
  set_target_properties(spherecal_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
  set_source_files_properties(${_pcl_code} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
endif()
if(NOT (SPHERECAL_SANITIZE OR SPHERECAL_FUZZ))
  # Start-up (issue 24): the library's interface names every PCL component (embedders get PCL
  # whole), but the executable records only the shared libraries it calls into, so that it
  # does not load libpcl_io and VTK (Debian's toolchain defaults to this; others may not).
  target_link_options(spherecal_cli PRIVATE -Wl,--as-needed)
endif()
install(TARGETS spherecal_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
