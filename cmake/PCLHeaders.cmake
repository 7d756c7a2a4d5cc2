# PCL without libpcl-dev, for the executable alone (README command 1): libpcl-dev's headers as
# scripts/install-deps --build takes them out of the package into .deps/pcl, and the one PCL
# library the executable links, libpcl_common (package libpcl-common1.13). What else the
# executable uses from PCL is templates, compiled into it (tools/pcl_*_code.cpp). The tests,
# the benches, the Python module and the installed CMake package need libpcl-dev's own CMake
# package: scripts/install-deps installs it, and then this file is not used.
# LZ4 is linked too (FLANN's headers call it).
# Sets PCL_INCLUDE_DIRS, PCL_LIBRARIES, PCL_VERSION and SPHERECAL_PCL_HEADERS_ONLY.
set(SPHERECAL_PCL_HEADERS "${CMAKE_SOURCE_DIR}/.deps/pcl/usr/include" CACHE PATH
  "include root holding PCL's headers (pcl-1.*/) and FLANN's (flann/) when libpcl-dev is not installed")
file(GLOB _spherecal_pcl_inc LIST_DIRECTORIES true "${SPHERECAL_PCL_HEADERS}/pcl-1.*")
if(NOT _spherecal_pcl_inc OR NOT EXISTS "${SPHERECAL_PCL_HEADERS}/flann/flann.hpp")
  message(FATAL_ERROR "PCL not found: neither libpcl-dev's CMake package (scripts/install-deps "
    "installs it) nor PCL's and FLANN's headers in ${SPHERECAL_PCL_HEADERS} (scripts/install-deps "
    "--build puts them there, enough for the executable alone: scripts/build --cli)")
endif()
if(SPHERECAL_BUILD_TESTS OR SPHERECAL_BUILD_BENCH OR SPHERECAL_PYTHON OR SPHERECAL_FUZZ)
  message(FATAL_ERROR "With PCL's headers alone (${SPHERECAL_PCL_HEADERS}, libpcl-dev's CMake package "
    "not found or not used) only the executable builds. Run scripts/install-deps for the tests, benches and Python module, "
    "or configure with -DSPHERECAL_BUILD_TESTS=OFF -DSPHERECAL_BUILD_BENCH=OFF -DSPHERECAL_PYTHON=OFF "
    "(scripts/build --cli does)")
endif()
list(GET _spherecal_pcl_inc -1 _spherecal_pcl_inc)
string(REGEX MATCH "[0-9]+\\.[0-9]+$" _spherecal_pcl_mm "${_spherecal_pcl_inc}")
find_library(SPHERECAL_PCL_COMMON_LIBRARY NAMES libpcl_common.so.${_spherecal_pcl_mm}
  DOC "PCL's common library, matching the headers in SPHERECAL_PCL_HEADERS")
if(NOT SPHERECAL_PCL_COMMON_LIBRARY)
  message(FATAL_ERROR "libpcl_common.so.${_spherecal_pcl_mm} not found, for the headers in "
    "${_spherecal_pcl_inc}: apt-get install libpcl-common${_spherecal_pcl_mm} (scripts/install-deps --build)")
endif()
# FLANN's headers (PCL's kd-tree, compiled into the executable) call LZ4, as libpcl-dev's
# FLANN target links it.
find_library(SPHERECAL_LZ4_LIBRARY NAMES lz4 DOC "LZ4, called by FLANN's headers")
if(NOT SPHERECAL_LZ4_LIBRARY)
  message(FATAL_ERROR "liblz4 not found (FLANN's headers call it): apt-get install liblz4-dev "
    "(scripts/install-deps --build)")
endif()
file(STRINGS "${_spherecal_pcl_inc}/pcl/pcl_config.h" _spherecal_pcl_version
  REGEX "^#define PCL_VERSION_PRETTY ")
string(REGEX MATCH "[0-9][0-9.]*" PCL_VERSION "${_spherecal_pcl_version}")
set(PCL_INCLUDE_DIRS "${_spherecal_pcl_inc}" "${SPHERECAL_PCL_HEADERS}")
set(PCL_LIBRARIES "${SPHERECAL_PCL_COMMON_LIBRARY}" "${SPHERECAL_LZ4_LIBRARY}")
# libpcl-dev's targets pass -fPIC (Qt 5's requirement, through VTK) to everything that links
# PCL, the executable's own files included: the same here, so that both ways build the same
# executable.
add_compile_options(-fPIC)
set(SPHERECAL_PCL_HEADERS_ONLY ON)
message(STATUS "PCL ${PCL_VERSION}: headers from ${_spherecal_pcl_inc}, library ${SPHERECAL_PCL_COMMON_LIBRARY} "
  "(libpcl-dev not installed: the executable alone, no tests, no install)")
