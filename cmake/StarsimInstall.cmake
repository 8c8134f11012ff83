# Installs the libraries, headers and an exported CMake package `starsim`
# (find_package(starsim) gives starsim::core, starsim::optics, ...).
include(CMakePackageConfigHelpers)
get_property(_modules GLOBAL PROPERTY STARSIM_MODULES)
get_property(_incdirs GLOBAL PROPERTY STARSIM_INCLUDE_DIRS)
install(TARGETS ${_modules} EXPORT starsimTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(_d ${_incdirs})
  install(DIRECTORY ${_d}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
if(TARGET starsim_cli)
  install(TARGETS starsim_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(EXPORT starsimTargets NAMESPACE starsim::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/starsim)
configure_package_config_file(cmake/starsimConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/starsimConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/starsim)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/starsimConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/starsimConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/starsimConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/starsim)
