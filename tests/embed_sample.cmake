# Installs the build tree into WORK_DIR/prefix, then builds and runs samples/embed against it.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
  RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "install failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/samples/embed -B ${WORK_DIR}/build
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configure of samples/embed failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build -j2 RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "build of samples/embed failed: ${rc}")
endif()
execute_process(COMMAND ${WORK_DIR}/build/embed_example ${SOURCE_DIR}/samples/paper-eye-to-hand/dataset.yaml
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(rc)
  message(FATAL_ERROR "embed_example failed: ${rc}")
endif()

# A class template on a point type the library is not compiled for: the build fails with
# SPHERECAL_REQUIRE_PRECOMPILED_POINT's message (the fix in words), not at the link.
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/embed_unsupported -B ${WORK_DIR}/unsupported
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "configure of tests/embed_unsupported failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/unsupported
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc)
  message(FATAL_ERROR "ArcTrim<pcl::PointXYZRGB> built without PCL_NO_PRECOMPILE")
endif()
if(NOT "${out}${err}" MATCHES "compiled for pcl::PointXYZ and pcl::PointXYZI only: for another point type, #define PCL_NO_PRECOMPILE")
  message(FATAL_ERROR "ArcTrim<pcl::PointXYZRGB> failed without naming PCL_NO_PRECOMPILE:\n${out}${err}")
endif()
message("ArcTrim<pcl::PointXYZRGB> refused at compile time, naming PCL_NO_PRECOMPILE")
