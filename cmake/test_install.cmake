# The package test (cmake -P): installs the build tree into a fresh prefix, generates a small
# model and a dressed scan with the installed CLI, configures and builds examples/cpp-consumer
# against the prefix alone, runs it on the scan and checks its height against `bodyshape fit` on
# the same input.
#   -DBUILD_DIR=<build tree> -DSOURCE_DIR=<source tree> -DWORK_DIR=<scratch folder, emptied>
#   -DGENERATOR=<CMake generator> -DCXX_COMPILER=<compiler>
#   optional: -DPYTHON=<interpreter> -DPYTHON_MODULE_DIR=<module folder relative to the prefix>
foreach(var BUILD_DIR SOURCE_DIR WORK_DIR GENERATOR CXX_COMPILER)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "test_install.cmake: -D${var}=... is required")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${cmd}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

message(STATUS "installing into ${prefix}")
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f lib/libbodyshape.a include/bodyshape/fit/pipeline.h bin/bodyshape
          lib/cmake/bodyshape/bodyshapeConfig.cmake lib/cmake/bodyshape/bodyshapeTargets.cmake)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "the install did not write ${prefix}/${f}")
  endif()
endforeach()

# A small proxy-topology model and one dressed scan, made by the installed CLI.
set(cli ${prefix}/bin/bodyshape)
run(${cli} -q synth database --out ${WORK_DIR}/db --subjects 6 --postures 2 --seed 5
    --resolution proxy:female1605)
run(${cli} -q train --database ${WORK_DIR}/db --out ${WORK_DIR}/model.npz)
run(${cli} -q synth scan --out ${WORK_DIR}/scan --postures 1 --seed 7
    --resolution proxy:female1605 --voxel 0.01 --clothes female_sportsuit01,shoes03)
set(scan ${WORK_DIR}/scan/scans/000.ply)
set(landmarks ${WORK_DIR}/scan/truth/landmarks.json)

message(STATUS "building examples/cpp-consumer against ${prefix}")
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/cpp-consumer -B ${WORK_DIR}/consumer
    -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
# The consumer must have been compiled against the installed headers, not the source tree.
file(GLOB_RECURSE flags ${WORK_DIR}/consumer/build.ninja ${WORK_DIR}/consumer/*flags.make)
foreach(f IN LISTS flags)
  file(READ ${f} text)
  string(FIND "${text}" "${SOURCE_DIR}/include" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "the consumer build uses the source tree's headers (${f})")
  endif()
endforeach()

run(${WORK_DIR}/consumer/fit_height ${WORK_DIR}/model.npz ${scan} ${landmarks})
set(consumer_output "${run_output}")
message(STATUS "consumer: ${consumer_output}")
if(NOT consumer_output MATCHES "^height ([0-9.e+-]+) m")
  message(FATAL_ERROR "unexpected consumer output: ${consumer_output}")
endif()
set(consumer_height ${CMAKE_MATCH_1})

# The oracle: the CLI's fit of the same scan with the same landmarks and default options.
run(${cli} -q fit --model ${WORK_DIR}/model.npz --landmarks ${landmarks} --mode postures
    --out ${WORK_DIR}/cli-fit ${scan})
file(READ ${WORK_DIR}/cli-fit/result.json result)
string(JSON cli_height GET "${result}" measurements height)
# CMake's math() has integers only: both heights are compared in micrometres (truncated). The
# consumer prints 6 significant digits, so the same fit agrees within a few micrometres.
foreach(which consumer cli)
  set(h ${${which}_height})
  string(REGEX MATCH "^([0-9]+)\\.?([0-9]*)" _ "${h}")
  set(int_part ${CMAKE_MATCH_1})
  string(SUBSTRING "${CMAKE_MATCH_2}000000" 0 6 frac)
  set(${which}_um "${int_part}${frac}")
endforeach()
math(EXPR diff "${consumer_um} - ${cli_um}")
if(diff GREATER 20 OR diff LESS -20)
  message(FATAL_ERROR "consumer height ${consumer_height} m differs from the CLI's ${cli_height} m")
endif()
message(STATUS "consumer height ${consumer_height} m, CLI ${cli_height} m: the same fit")

# The installed Python module, from the prefix alone, reads the same model.
if(DEFINED PYTHON)
  file(WRITE ${WORK_DIR}/load_model.py [=[
import sys
import bodyshape
assert bodyshape.__file__.startswith(sys.argv[2]), bodyshape.__file__
print(bodyshape.Model.load(sys.argv[1]).num_vertices)
]=])
  run(${CMAKE_COMMAND} -E env PYTHONPATH=${prefix}/${PYTHON_MODULE_DIR} ${PYTHON}
      ${WORK_DIR}/load_model.py ${WORK_DIR}/model.npz ${prefix})
  string(STRIP "${run_output}" vertices)
  if(NOT vertices EQUAL 1605)
    message(FATAL_ERROR "the installed Python module read ${vertices} vertices, expected 1605")
  endif()
  message(STATUS "the installed Python module loads the model")
endif()
