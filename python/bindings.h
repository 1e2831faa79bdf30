// The parts of the module `bodyshape`, one function per source file, called by module.cpp.
#pragma once

#include <pybind11/pybind11.h>

namespace bodyshape::py {

void bind_mesh(pybind11::module_& m);   ///< read_mesh, write_mesh, landmark files (mesh.cpp)
void bind_model(pybind11::module_& m);  ///< Model, measure, synth_database, train (model.cpp)
void bind_fit(pybind11::module_& m);    ///< fit, FitResult, FrameResult (fit.cpp)
void bind_synth(pybind11::module_& m);  ///< synth_scan, synth_sequence, ScanSet (synth.cpp)

}  // namespace bodyshape::py
