#include "bodyshape/core/enum_names.h"

#include <gtest/gtest.h>

#include "bodyshape/core/status.h"
#include "bodyshape/eval/eval.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/train/train.h"

namespace bodyshape {
namespace {

TEST(EnumNames, EveryParsedNameRoundTrips) {
  for (Experiment e :
       {Experiment::kE1, Experiment::kE2, Experiment::kE3, Experiment::kE4, Experiment::kBudget})
    EXPECT_EQ(parse_experiment(to_string(e)), e) << to_string(e);
  for (Motion m : {Motion::kSquat, Motion::kWalk, Motion::kKick, Motion::kDance})
    EXPECT_EQ(parse_motion(to_string(m)), m) << to_string(m);
  for (FitMode m : {FitMode::kSequence, FitMode::kPostures})
    EXPECT_EQ(parse_fit_mode(to_string(m)), m) << to_string(m);
  for (WeightsMethod m : {WeightsMethod::kAssets, WeightsMethod::kBoneHeat})
    EXPECT_EQ(parse_weights_method(to_string(m)), m) << to_string(m);
  for (SolverStatus s :
       {SolverStatus::kConverged, SolverStatus::kMaxIterations, SolverStatus::kFailed})
    EXPECT_EQ(parse_solver_status(to_string(s)), s) << to_string(s);
  EXPECT_THROW(parse_solver_status("done"), InvalidInput);
}

enum class Colour { kRed, kGreen, kBlue, kUnnamed };
constexpr EnumNames<Colour, 3> kColours{
    {{Colour::kRed, "red"}, {Colour::kGreen, "green"}, {Colour::kBlue, "blue"}}};

TEST(EnumNames, CaseIsIgnoredAndAnUnknownNameListsTheKnownOnes) {
  EXPECT_EQ(parse_enum(kColours, "GReen", "colour"), Colour::kGreen);
  EXPECT_STREQ(enum_name(kColours, Colour::kBlue), "blue");
  EXPECT_STREQ(enum_name(kColours, Colour::kUnnamed), "unknown");
  try {
    parse_enum(kColours, "gren", "colour");
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "unknown colour \"gren\" (expected red, green or blue)");
  }
  EXPECT_THROW(parse_enum(kColours, "", "colour"), InvalidInput);
  EXPECT_THROW(parse_enum(kColours, "red ", "colour"), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
