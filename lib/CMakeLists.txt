# The library is built room by room (static, PIC) so each room and its tests build on their
# own; spherecal::spherecal is the interface target that links them all.
set(SPHERECAL_ROOMS core geometry io cell_io sample_consensus profile registration sim calibration report planning json)
set(_prev "")
foreach(room IN LISTS SPHERECAL_ROOMS)
  file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${room}/*.cpp)
  if(NOT _src)  # a room still being written: keep the target graph valid
    set(_src ${CMAKE_CURRENT_BINARY_DIR}/empty_${room}.cpp)
    file(WRITE ${_src} "// room ${room} has no sources yet\n")
  endif()
  add_library(spherecal_${room} STATIC ${_src})
  set_target_properties(spherecal_${room} PROPERTIES EXPORT_NAME ${room})
  # Each room has its own include root (include/<room>/spherecal/...): a room sees only its
  # own headers and those of the rooms it links, so a wrong-way include fails to build.
  target_include_directories(spherecal_${room} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include/${room}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  install(DIRECTORY include/${room}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  target_compile_features(spherecal_${room} PUBLIC cxx_std_17)
  if(SPHERECAL_UNITY)
    set_target_properties(spherecal_${room} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 16)
    # *_xyzi.cpp: instantiations for pcl::PointXYZI the executable does not use, kept in
    # objects of their own so that it does not link them (a static library's objects are
    # linked only where used; a unity batch is one object).
    set(_xyzi ${_src})
    list(FILTER _xyzi INCLUDE REGEX "_xyzi\\.cpp$")
    if(_xyzi)
      set_source_files_properties(${_xyzi} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
    endif()
  endif()
  list(APPEND _targets spherecal_${room})
endforeach()

target_link_libraries(spherecal_core PUBLIC Eigen3::Eigen)
target_compile_definitions(spherecal_core PRIVATE SPHERECAL_VERSION="${PROJECT_VERSION}")
# io reads rotations through geometry's header-only so3.h and scanner_transform.h and calls
# nothing compiled in geometry, so it links geometry's headers alone: a build of the readers
# alone (scripts/test's sanitizer pass and fuzz targets) does not compile the fits.
add_library(spherecal_geometry_headers INTERFACE)
set_target_properties(spherecal_geometry_headers PROPERTIES EXPORT_NAME geometry_headers)
target_include_directories(spherecal_geometry_headers INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include/geometry>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(spherecal_geometry_headers INTERFACE spherecal_core)
list(APPEND _targets spherecal_geometry_headers)
target_link_libraries(spherecal_io PUBLIC spherecal_core spherecal_geometry_headers ${PCL_LIBRARIES} PRIVATE yaml-cpp)
target_include_directories(spherecal_io SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
# cell_io: what cells produce and read (robot programs, text profiles); writes datasets through io.
target_link_libraries(spherecal_cell_io PUBLIC spherecal_io PRIVATE yaml-cpp)
target_link_libraries(spherecal_geometry PUBLIC spherecal_core)
# The circle fit's passes are `omp simd` loops (no OpenMP runtime); trapping math and errno
# would keep sqrt and the masked divisions from vectorizing (circle_fit.cpp). No effect on
# results: no reassociation, no finite-math assumptions.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(spherecal_geometry PRIVATE -fopenmp-simd -fno-trapping-math -fno-math-errno)
endif()
target_link_libraries(spherecal_sample_consensus PUBLIC spherecal_geometry ${PCL_LIBRARIES})
target_include_directories(spherecal_sample_consensus SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_link_libraries(spherecal_profile PUBLIC spherecal_sample_consensus spherecal_filters)
target_link_libraries(spherecal_registration PUBLIC spherecal_core spherecal_geometry ${PCL_LIBRARIES})
target_include_directories(spherecal_registration SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_link_libraries(spherecal_sim PUBLIC spherecal_io spherecal_geometry PRIVATE yaml-cpp)
target_link_libraries(spherecal_calibration PUBLIC spherecal_io spherecal_geometry
  spherecal_profile spherecal_registration Threads::Threads PRIVATE yaml-cpp)

# report: HTML pages with Vega 5 plots. The plotting library is Debian's libjs-vega, read
# when a report is generated (so it follows Debian's updates and stays out of the binary):
# its folder is found here and compiled in; a missing file is a run-time IoError naming it.
find_path(SPHERECAL_VEGA_DIR vega-util.min.js PATHS /usr/share/javascript/vega NO_DEFAULT_PATH
  DOC "folder of Debian's libjs-vega modules (vega-*.min.js), inlined into the reports")
if(NOT SPHERECAL_VEGA_DIR)
  message(WARNING "libjs-vega not found (scripts/install-deps installs it): `spherecal report` will "
                  "fail until /usr/share/javascript/vega exists or SPHERECAL_VEGA_DIR is set at run time")
  set(_vega_dir /usr/share/javascript/vega)
else()
  set(_vega_dir ${SPHERECAL_VEGA_DIR})
endif()
target_compile_definitions(spherecal_report PRIVATE SPHERECAL_VEGA_DIR="${_vega_dir}")
target_link_libraries(spherecal_report PUBLIC spherecal_calibration spherecal_io
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

# planning: pose-set design and checks (`plan`, `check`); nothing but tools depends on it.
target_link_libraries(spherecal_planning PUBLIC spherecal_registration spherecal_geometry spherecal_sim
  spherecal_cell_io spherecal_io PRIVATE yaml-cpp)

# json: the `fit --json` object, shared by the CLI and the Python module (python/).
target_link_libraries(spherecal_json PUBLIC spherecal_calibration
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

add_library(spherecal INTERFACE)
target_link_libraries(spherecal INTERFACE ${_targets})
add_library(spherecal::spherecal ALIAS spherecal)

install(TARGETS spherecal ${_targets} EXPORT spherecalTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
