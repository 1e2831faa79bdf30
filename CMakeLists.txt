cmake_minimum_required(VERSION 3.25)
project(bodyshape VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BODYSHAPE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BODYSHAPE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(BODYSHAPE_BUILD_BENCH "Build the Google Benchmark programs" ON)
# The Python module (python/, docs/PYTHON.md): on when Debian's pybind11-dev and the interpreter's
# headers are found. Debian's /usr/bin/python3 is preferred over whatever python3 comes first on
# PATH (a pyenv shim, a virtualenv), whose numpy and pytest may be missing; pass
# -DPython3_EXECUTABLE=... to choose another. Off under the sanitizers (an ASan runtime cannot be
# loaded into an uninstrumented interpreter).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_Development.Module_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(pybind11_FOUND AND NOT BODYSHAPE_SANITIZE)
  set(BODYSHAPE_PYTHON_DEFAULT ON)
else()
  set(BODYSHAPE_PYTHON_DEFAULT OFF)
endif()
option(BODYSHAPE_PYTHON "Build the Python module (pybind11)" ${BODYSHAPE_PYTHON_DEFAULT})

if(BODYSHAPE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)

# --- Dependencies: Debian packages only (scripts/install-deps.sh installs them). ---
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED)
find_package(CURL REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(nanoflann REQUIRED)
find_package(embree 3 REQUIRED)
# OpenVDB 10 (sparse TSDF volume and mesh extraction of the virtual scanner): Debian ships only a
# Find module, not a config file.
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
# Quadric edge-collapse decimation (mesh/simplify.h): scans at a real capture's resolution.
find_package(meshoptimizer REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
# CSV tables of `bodyshape report`: Debian's libcsv-dev ships neither a CMake nor a pkg-config file.
find_path(LIBCSV_INCLUDE_DIR csv.h REQUIRED)
find_library(LIBCSV_LIBRARY csv REQUIRED)
# Supernodal sparse Cholesky (fit/scan_term.cpp): Debian's SuiteSparse 5 ships no CMake file.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_path(LBFGSPP_INCLUDE_DIR LBFGS.h PATH_SUFFIXES LBFGSpp REQUIRED)
cmake_path(GET LBFGSPP_INCLUDE_DIR PARENT_PATH LBFGSPP_ROOT)

set(BODYSHAPE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

# --- The library: one target; the folders under src/ are the pipeline's modules. ---
file(GLOB_RECURSE BODYSHAPE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
# Versioned data files compiled into the library (so the binary needs no data folder).
file(READ ${PROJECT_SOURCE_DIR}/data/landmarks/hm08.json BODYSHAPE_HM08_LANDMARKS_JSON)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/landmarks/hm08.json)
configure_file(${PROJECT_SOURCE_DIR}/src/landmarks/embedded_data.cpp.in
  ${PROJECT_BINARY_DIR}/generated/embedded_data.cpp @ONLY)
add_library(bodyshape STATIC ${BODYSHAPE_SOURCES} ${PROJECT_BINARY_DIR}/generated/embedded_data.cpp)
target_include_directories(bodyshape PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_include_directories(bodyshape SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})
# No installed header includes LBFGS++, so the installed package does not carry its folder.
target_include_directories(bodyshape SYSTEM PUBLIC $<BUILD_INTERFACE:${LBFGSPP_ROOT}>)
target_link_libraries(bodyshape PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX
  Threads::Threads nanoflann::nanoflann PRIVATE CURL::libcurl OpenSSL::Crypto embree
  OpenVDB::openvdb meshoptimizer::meshoptimizer PkgConfig::STB PkgConfig::LIBZIP ${LIBCSV_LIBRARY} ${CHOLMOD_LIBRARY})
target_compile_options(bodyshape PRIVATE ${BODYSHAPE_WARNINGS})
# The source folder is where the library looks for data/ and ../shared/makehuman; programs
# built against the installed package have no use for it.
target_compile_definitions(bodyshape PUBLIC
  $<BUILD_INTERFACE:BODYSHAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}">
  BODYSHAPE_VERSION="${PROJECT_VERSION}")
if(BODYSHAPE_PYTHON)
  # The static library is linked into the module, a shared object.
  set_target_properties(bodyshape PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

# --- The command-line tool: thin, parses flags and calls the library. ---
file(GLOB BODYSHAPE_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/bodyshape/*.cpp)
add_executable(bodyshape_cli ${BODYSHAPE_APP_SOURCES})
set_target_properties(bodyshape_cli PROPERTIES OUTPUT_NAME bodyshape)
target_link_libraries(bodyshape_cli PRIVATE bodyshape CLI11::CLI11)
target_compile_options(bodyshape_cli PRIVATE ${BODYSHAPE_WARNINGS})

file(GLOB_RECURSE BODYSHAPE_TEST_SUPPORT CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*_fixtures.cpp)
if(BODYSHAPE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # The test sources, relative to tests/ (empty: every *_test.cpp). The sanitizer pass of
  # scripts/test.sh builds only the files of its suites.
  set(BODYSHAPE_TEST_FILES "" CACHE STRING "Test sources to build, relative to tests/, ;-separated (empty: all)")
  if(BODYSHAPE_TEST_FILES)
    list(TRANSFORM BODYSHAPE_TEST_FILES PREPEND ${PROJECT_SOURCE_DIR}/tests/ OUTPUT_VARIABLE BODYSHAPE_TEST_SOURCES)
  else()
    file(GLOB_RECURSE BODYSHAPE_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*_test.cpp)
  endif()
  add_executable(bodyshape_tests ${BODYSHAPE_TEST_SOURCES} ${BODYSHAPE_TEST_SUPPORT} ${PROJECT_SOURCE_DIR}/tests/test_util.cpp)
  target_include_directories(bodyshape_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  # The Slurm scripts of `bodyshape batch --slurm` are free functions without CLI11, tested
  # directly (tests/apps/batch_slurm_test.cpp).
  target_sources(bodyshape_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps/bodyshape/batch_slurm.cpp)
  target_include_directories(bodyshape_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps/bodyshape)
  target_link_libraries(bodyshape_tests PRIVATE bodyshape GTest::gtest GTest::gtest_main)
  target_compile_definitions(bodyshape_tests PRIVATE
    BODYSHAPE_CLI_PATH="$<TARGET_FILE:bodyshape_cli>")
  add_dependencies(bodyshape_tests bodyshape_cli)
  # OMP_WAIT_POLICY=passive: ctest -j runs several OpenMP processes on few cores, where GCC's
  # default spin-waiting threads take the cores from each other (BM_HumanEnergyAndGradient on a
  # loaded 2-core machine: 36.6 ms with 2 spinning threads, 3.7 ms passive; docs/RESULTS.md).
  gtest_discover_tests(bodyshape_tests DISCOVERY_TIMEOUT 120
                       PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=passive")
  # The include direction of the modules (docs/DESIGN.md §13): no module includes a higher one.
  # The second test checks that the checker reports an upward include at all.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME Layers.IncludesFollowTheModuleOrder
           COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_layers.py
                   --root ${PROJECT_SOURCE_DIR})
  add_test(NAME Layers.CheckerReportsAnUpwardInclude
           COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_layers.py --self-test)
  set_tests_properties(Layers.IncludesFollowTheModuleOrder Layers.CheckerReportsAnUpwardInclude
                       PROPERTIES TIMEOUT 60)
  # `bodyshape batch --slurm --submit` on a single-node Slurm cluster that the script starts and
  # stops itself (about 30 s); skipped, with the reason printed, where Slurm is not installed or
  # its daemons cannot run (exit 77).
  add_test(NAME Slurm.BatchArrayOnASingleNodeCluster
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/slurm/slurm_batch_test.sh
                   $<TARGET_FILE:bodyshape_cli>)
  set_tests_properties(Slurm.BatchArrayOnASingleNodeCluster PROPERTIES
                       SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "OMP_WAIT_POLICY=passive")
endif()

if(BODYSHAPE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB BODYSHAPE_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*_bench.cpp)
  if(BODYSHAPE_BENCH_SOURCES)
    add_executable(bodyshape_bench ${BODYSHAPE_BENCH_SOURCES} ${BODYSHAPE_TEST_SUPPORT} ${PROJECT_SOURCE_DIR}/tests/test_util.cpp)
    target_include_directories(bodyshape_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_compile_definitions(bodyshape_bench PRIVATE BODYSHAPE_CLI_PATH="$<TARGET_FILE:bodyshape_cli>")
    target_link_libraries(bodyshape_bench PRIVATE bodyshape benchmark::benchmark benchmark::benchmark_main)
  endif()
endif()

if(BODYSHAPE_PYTHON)
  add_subdirectory(python)
endif()

# --- Installation: library, headers, CLI and the CMake package bodyshape::bodyshape
# (cmake/install.cmake, examples/cpp-consumer/). ---
include(cmake/install.cmake)
