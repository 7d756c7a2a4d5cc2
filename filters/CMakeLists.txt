file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT _src)
  set(_src ${CMAKE_CURRENT_BINARY_DIR}/empty_filters.cpp)
  file(WRITE ${_src} "// filters has no sources yet\n")
endif()
add_library(spherecal_filters STATIC ${_src})
set_target_properties(spherecal_filters PROPERTIES EXPORT_NAME filters)
target_include_directories(spherecal_filters PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(spherecal_filters SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_link_libraries(spherecal_filters PUBLIC spherecal_geometry ${PCL_LIBRARIES})
add_library(spherecal::filters ALIAS spherecal_filters)
install(TARGETS spherecal_filters EXPORT spherecalTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
