// fit_height MODEL SCAN LANDMARKS: reads a scan and its 14 landmarks, loads a trained model,
// fits the body under the clothes (one static scan, paper §5) and prints the estimated height.
// The smallest program built against the installed bodyshape package.
#include <exception>
#include <iostream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/model/model.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: fit_height MODEL.npz SCAN.ply LANDMARKS.json\n";
    return 2;
  }
  try {
    const bodyshape::Model model = bodyshape::read_model(argv[1]);
    // In metres and without scanner debris, as `bodyshape fit` prepares every scan.
    const bodyshape::PreparedScan scan =
        bodyshape::prepare_scan(bodyshape::read_mesh(argv[2]), argv[2]);
    const std::vector<bodyshape::LandmarkPositions> landmarks = bodyshape::read_landmarks(argv[3]);

    bodyshape::FitOptions options;
    options.mode = bodyshape::FitMode::kPostures;
    const bodyshape::Fitter fitter(model, options);
    const bodyshape::FitRun run = bodyshape::fit_scans(fitter, {scan.mesh}, {landmarks.front()});
    if (run.failed > 0) {
      std::cerr << "fit_height: the fit failed: " << run.frames.front().failure << "\n";
      return 1;
    }
    std::cout << "height " << run.shape.measurements.height << " m\n";
    return 0;
  } catch (const bodyshape::Error& e) {
    std::cerr << "fit_height: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "fit_height: " << e.what() << "\n";
    return 1;
  }
}
