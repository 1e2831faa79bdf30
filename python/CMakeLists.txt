# The Python module `bodyshape` (docs/PYTHON.md): pybind11 bindings of the library, numpy arrays
# in and out. Built into <build>/python/, so `PYTHONPATH=<build>/python python3 -c "import
# bodyshape"` works from the build tree; installed into BODYSHAPE_PYTHON_INSTALL_DIR.
file(GLOB BODYSHAPE_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# NO_EXTRAS: no link-time optimisation (slow on small machines, nothing to gain in glue code).
pybind11_add_module(bodyshape_py NO_EXTRAS ${BODYSHAPE_PY_SOURCES})
set_target_properties(bodyshape_py PROPERTIES OUTPUT_NAME bodyshape
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(bodyshape_py PRIVATE bodyshape)
target_compile_options(bodyshape_py PRIVATE ${BODYSHAPE_WARNINGS})

set(BODYSHAPE_PYTHON_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages
    CACHE STRING "Where the Python module is installed, relative to the prefix")
install(TARGETS bodyshape_py LIBRARY DESTINATION ${BODYSHAPE_PYTHON_INSTALL_DIR})

# pytest through CTest, so the README's test command (scripts/test.sh) runs it: one test per
# file, with the module's folder on PYTHONPATH and the CLI the fits are compared with. Each test
# has its own scratch folder in the build tree (--basetemp, emptied by pytest on start), so
# concurrent runs never share or clean up each other's files.
if(BODYSHAPE_BUILD_TESTS)
  file(GLOB BODYSHAPE_PYTESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(file IN LISTS BODYSHAPE_PYTESTS)
    get_filename_component(name ${file} NAME_WE)
    string(REGEX REPLACE "^test_" "" name ${name})
    add_test(NAME Python.${name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                     --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-${name} ${file})
    set_tests_properties(Python.${name} PROPERTIES TIMEOUT 600 ENVIRONMENT
      "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};BODYSHAPE_CLI=$<TARGET_FILE:bodyshape_cli>;OMP_WAIT_POLICY=passive;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()
