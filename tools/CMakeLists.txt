file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(spherecal_cli ${_src})
set_target_properties(spherecal_cli PROPERTIES OUTPUT_NAME spherecal)
target_link_libraries(spherecal_cli PRIVATE spherecal spherecal_sim spherecal_planning CLI11::CLI11 nlohmann_json::nlohmann_json)
# Start-up (issue 24): the library's interface names every PCL component (embedders get PCL
# whole), but the executable records only the shared libraries it calls into, so that it
# does not load libpcl_io and VTK (Debian's toolchain defaults to this; others may not).
target_link_options(spherecal_cli PRIVATE -Wl,--as-needed)
install(TARGETS spherecal_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
