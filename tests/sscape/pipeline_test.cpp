// The S-SCAPE fit with the main method's inputs and outputs (DESIGN §7).
#include "bodyshape/sscape/pipeline.h"

#include <gtest/gtest.h>

#include <iostream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/synth/scan_set.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::proxy_test_sscape_model;
using testing::TempDir;

// Sequence mode: landmarks given on frame 0 only, later frames tracked from the previous
// frame's fitted body; one shape for all frames.
TEST(SscapeFit, SequenceTracksLandmarksFromThePreviousFrame) {
  const TempDir t;
  ScanSetOptions so;
  so.out = t / "seq";
  so.seed = 907;
  so.resolution = "proxy:female1605";
  so.scanner.voxel_size = 0.015;
  // The first frames of the paper's 31-frame squat (small steps, as a sequence has).
  generate_sequence(testing::test_factory(), Motion::kSquat, 31, so);
  const ScanSetFiles set = read_scan_set(so.out);
  std::vector<Mesh> scans;
  for (size_t i = 0; i < 3; ++i) scans.push_back(read_mesh(set.scans[i]));
  SscapeScansOptions o;
  o.mode = FitMode::kSequence;
  const FitRun run = fit_sscape_scans(proxy_test_sscape_model(), scans, {set.landmarks[0]}, o);
  ASSERT_EQ(run.frames.size(), 3u);
  EXPECT_EQ(run.failed, 0);
  EXPECT_TRUE(run.frames[0].landmarks_given);
  for (size_t i = 0; i < 3; ++i) {
    const FrameFit& f = run.frames[i];
    const double lm = (f.landmarks - set.landmarks[i]).rowwise().norm().mean();
    const double truth = (f.body - read_mesh(set.truth_bodies[i]).V).rowwise().norm().mean();
    std::cout << "[ measured ] S-SCAPE squat frame " << i << ": landmark error " << lm * 1000
              << " mm, vertex error " << truth * 1000 << " mm, to scan " << f.mean_distance * 1000
              << " mm\n";
    if (i > 0) EXPECT_FALSE(f.landmarks_given);
    EXPECT_LT(lm, 0.05) << i;     // tracked landmarks stay on their body part
    EXPECT_LT(truth, 0.03) << i;  // a bare body: the fit is close to the truth
  }
  // One shape: every frame's body is the standard body posed.
  EXPECT_EQ(run.shape.frames, (std::vector<int>{0, 1, 2}));
  EXPECT_GT(run.shape.scale, 0);
  // Postures mode without one landmark set per scan is bad input.
  o.mode = FitMode::kPostures;
  EXPECT_THROW(fit_sscape_scans(proxy_test_sscape_model(), scans, {set.landmarks[0]}, o),
               InvalidInput);
}

}  // namespace
}  // namespace bodyshape
