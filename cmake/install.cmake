# Installation rules: `cmake --install BUILD --prefix PREFIX` puts the static library, the
# public headers and the CLI under PREFIX, and a CMake package beside them so that another
# project can
#   find_package(bodyshape 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE bodyshape::bodyshape)
# (examples/cpp-consumer/). Included from the top-level CMakeLists.txt after the targets exist.
include(CMakePackageConfigHelpers)

set(BODYSHAPE_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/bodyshape
    CACHE STRING "Where bodyshapeConfig.cmake is installed, relative to the prefix")

install(TARGETS bodyshape EXPORT bodyshapeTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS bodyshape_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/bodyshape
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
install(EXPORT bodyshapeTargets NAMESPACE bodyshape:: DESTINATION ${BODYSHAPE_INSTALL_CMAKEDIR})

# The library is static, so its private dependencies are link dependencies of every consumer:
# the package finds them all. OpenVDB comes with a Find module only (see CMakeLists.txt); its
# folder is recorded for the consumer.
set(BODYSHAPE_OPENVDB_MODULE_DIR /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/bodyshapeConfig.cmake.in
  ${PROJECT_BINARY_DIR}/cmake/bodyshapeConfig.cmake
  INSTALL_DESTINATION ${BODYSHAPE_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cmake/bodyshapeConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cmake/bodyshapeConfig.cmake
              ${PROJECT_BINARY_DIR}/cmake/bodyshapeConfigVersion.cmake
        DESTINATION ${BODYSHAPE_INSTALL_CMAKEDIR})

# The package test: install into a temporary prefix, build examples/cpp-consumer against it and
# fit a small generated scan with it (cmake/test_install.cmake); with the Python module, import
# the installed one too.
if(BODYSHAPE_BUILD_TESTS)
  set(BODYSHAPE_PACKAGE_TEST_PYTHON)
  if(BODYSHAPE_PYTHON)
    set(BODYSHAPE_PACKAGE_TEST_PYTHON -DPYTHON=${Python3_EXECUTABLE}
        -DPYTHON_MODULE_DIR=${BODYSHAPE_PYTHON_INSTALL_DIR})
  endif()
  add_test(NAME Package.ConsumerBuildsAgainstTheInstalledPrefixAndFits
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DWORK_DIR=${PROJECT_BINARY_DIR}/package-test
                   -DGENERATOR=${CMAKE_GENERATOR}
                   -DCXX_COMPILER=${CMAKE_CXX_COMPILER} ${BODYSHAPE_PACKAGE_TEST_PYTHON}
                   -P ${CMAKE_CURRENT_LIST_DIR}/test_install.cmake)
  set_tests_properties(Package.ConsumerBuildsAgainstTheInstalledPrefixAndFits PROPERTIES
                       TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=passive")
endif()
