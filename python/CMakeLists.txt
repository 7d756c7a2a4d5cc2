# SPDX-License-Identifier: BSD-3-Clause
# `import spherecal`: the library as a Python module (pybind11), built into
# ${CMAKE_BINARY_DIR}/python/spherecal/ so that PYTHONPATH=build/python imports it, and
# installed where Debian's python3 imports it. On when Python 3's development files and
# pybind11 are found (scripts/install-deps installs both); a message says why it is skipped.

# Debian's interpreter: scripts/install-deps installs numpy, pytest and Open3D for it, and an
# interpreter earlier in PATH (pyenv, a virtualenv) would not see them. -DPython3_EXECUTABLE=
# chooses another.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.7 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "spherecal: Python module skipped (needs Python 3 development files and pybind11: "
                 "scripts/install-deps installs python3-dev and pybind11-dev)")
  return()
endif()
message(STATUS "spherecal: Python module for ${Python3_EXECUTABLE} (${Python3_VERSION}), pybind11 ${pybind11_VERSION}")

set(_pkg ${CMAKE_BINARY_DIR}/python/spherecal)
# NO_EXTRAS: no LTO (its serial link took minutes on the shared 2-core host) and no strip
# (profiles name the module's functions); visibility stays hidden.
pybind11_add_module(spherecal_python MODULE NO_EXTRAS src/module.cpp src/fit.cpp src/calibration.cpp)
set_target_properties(spherecal_python PROPERTIES
  OUTPUT_NAME _spherecal
  LIBRARY_OUTPUT_DIRECTORY ${_pkg})
target_link_libraries(spherecal_python PRIVATE spherecal spherecal_sim)
if(SPHERECAL_UNITY OR SPHERECAL_UNITY_TESTS)
  # Its three files as one compiler run (pybind11, Eigen and PCL headers parsed once): their
  # compile steps 36.2 s (a4e2a5e's CI dry run) -> 26.3 s (826a30f's; 18.6 s compiled alone),
  # bench/setup/ninja-times.sh BUILD python.dir.
  set_target_properties(spherecal_python PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
endif()
# The static libraries' symbols stay inside the module (PyInit__spherecal and a few weak
# libstdc++ template instances are exported).
target_link_options(spherecal_python PRIVATE -Wl,--exclude-libs,ALL)
# The package's pure-Python part beside the extension, copied whenever a source changes.
set(_py_files __init__.py __init__.pyi py.typed)
set(_copied "")
foreach(f IN LISTS _py_files)
  add_custom_command(OUTPUT ${_pkg}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/spherecal/${f} ${_pkg}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/spherecal/${f})
  list(APPEND _copied ${_pkg}/${f})
endforeach()
add_custom_target(spherecal_python_files ALL DEPENDS ${_copied})
add_dependencies(spherecal_python spherecal_python_files)

# Where Debian's python3 imports it: /usr/lib/python3/dist-packages for prefix /usr,
# <prefix>/lib/python3.X/dist-packages otherwise (/usr/local: on Debian's default sys.path).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(_site lib/python3/dist-packages)
else()
  set(_site lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
endif()
set(SPHERECAL_PYTHON_INSTALL_DIR ${_site} CACHE STRING
  "where cmake --install puts the spherecal package (relative: to CMAKE_INSTALL_PREFIX)")
install(TARGETS spherecal_python LIBRARY DESTINATION ${SPHERECAL_PYTHON_INSTALL_DIR}/spherecal)
list(TRANSFORM _py_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/spherecal/)
install(FILES ${_py_files} DESTINATION ${SPHERECAL_PYTHON_INSTALL_DIR}/spherecal)

# The suite needs pytest and numpy (python3-pytest, python3-numpy; Open3D's test skips itself).
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest, numpy"
  RESULT_VARIABLE _py_test_deps OUTPUT_QUIET ERROR_QUIET)
if(SPHERECAL_BUILD_TESTS AND NOT _py_test_deps EQUAL 0)
  message(WARNING "spherecal: the Python tests are not registered: ${Python3_EXECUTABLE} cannot import "
                  "pytest and numpy (scripts/install-deps installs python3-pytest, python3-numpy)")
elseif(SPHERECAL_BUILD_TESTS)
  add_test(NAME python_module
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_module PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SPHERECAL_BIN=$<TARGET_FILE:spherecal_cli>;SPHERECAL_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()
