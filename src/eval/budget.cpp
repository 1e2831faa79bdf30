// The error budget (eval.h, run_budget): the truth substituted for one step's output at a time,
// cumulatively, on held-out subjects of four populations.
#include <array>
#include <numeric>

#include "bodyshape/eval/eval.h"
#include "bodyshape/fit/posture_fit.h"
#include "bodyshape/fit/unpose.h"
#include "bodyshape/skeleton/rigged_template.h"
#include "bodyshape/skeleton/skinning.h"
#include "bodyshape/sscape/sscape.h"
#include "context.h"

namespace bodyshape {

using namespace eval_internal;

namespace {

// One row of the budget: every vertex error (mm) and one measurement error (mm, estimate −
// truth, height chest waist hip in kMeasure's order) per subject.
struct Row {
  std::vector<double> vertex_mm;
  std::vector<std::array<double, 4>> measurement_mm;
};

struct Population {
  const char* name;
  // Garments for a subject (male or not, index k); empty: bare.
  std::vector<std::string> (*clothes)(bool male, int k);
  Clothing clothing;  // what the fits are told the subjects wear
};

std::vector<std::string> bare(bool, int) {
  return {};
}
std::vector<std::string> casual_a(bool male, int) {
  return {male ? "male_casualsuit01" : "female_casualsuit01", "shoes03"};
}
std::vector<std::string> casual_b(bool male, int) {
  return {male ? "male_casualsuit02" : "female_casualsuit02", "shoes03"};
}
std::vector<std::string> loose(bool male, int) {
  return {male ? "male_elegantsuit01" : "female_elegantsuit01", "shoes03"};
}

const std::vector<Population>& populations(bool quick) {
  static const std::vector<Population> all = {{"bare", bare, Clothing::kMinimal},
                                              {"casual_a", casual_a, Clothing::kDressed},
                                              {"casual_b", casual_b, Clothing::kDressed},
                                              {"loose", loose, Clothing::kDressed}};
  static const std::vector<Population> few = {{"bare", bare, Clothing::kMinimal},
                                              {"casual_a", casual_a, Clothing::kDressed}};
  return quick ? few : all;
}

// The rows, in the order of the table (ours first, then S-SCAPE's two).
constexpr const char* kRows[] = {"pipeline",    "posture", "shape",           "unposing",
                                 "shape space", "truth",   "sscape pipeline", "sscape shape space"};
constexpr int kNumRows = 8;
enum RowIndex {
  kPipeline,
  kPosture,
  kShape,
  kUnposing,
  kShapeSpace,
  kTruth,
  kSscapePipeline,
  kSscapeShapeSpace
};

// Vertex distances (mm) after moving `a`'s centroid onto `b`'s.
std::vector<double> centred_mm(const Vertices& a, const Vertices& b) {
  const Eigen::RowVector3d shift = b.colwise().mean() - a.colwise().mean();
  return to_truth_mm(a.rowwise() + shift, b);
}

// `r.vertex_mm` holds whole bodies in the template's vertex order, so entry i is vertex
// i mod #V, of part parts[i mod #V].
json row_json(const Row& r, const std::vector<BodyPart>& parts) {
  json j = {{"vertex_error_mm", to_json(sample_stats(r.vertex_mm))},
            {"subjects", r.measurement_mm.size()}};
  std::array<std::vector<double>, kNumBodyParts> by_part;
  for (size_t i = 0; i < r.vertex_mm.size(); ++i)
    by_part[size_t(parts[i % parts.size()])].push_back(r.vertex_mm[i]);
  for (int q = 0; q < kNumBodyParts; ++q)
    j["vertex_error_by_part_mm"][std::string(kBodyPartNames[size_t(q)])] =
        to_json(sample_stats(by_part[size_t(q)]));
  for (int q = 0; q < 4; ++q) {
    std::vector<double> e, a;
    for (const auto& m : r.measurement_mm) {
      if (std::isnan(m[size_t(q)])) continue;
      e.push_back(m[size_t(q)]);
      a.push_back(std::abs(m[size_t(q)]));
    }
    j["measurement_error_mm"][kMeasure[q]] = to_json(sample_stats(e));
    j["measurement_abs_error_mm"][kMeasure[q]] = to_json(sample_stats(a));
  }
  return j;
}

}  // namespace

EvalResult run_budget(const BodyFactory& factory, const EvalOptions& options) {
  Context c(Experiment::kBudget, factory, options);
  const Trained t = c.train(all_subjects(c.sizes), "all");
  const Model& model = t.ours;
  const RiggedTemplate& rigged = model.rigged;
  const LaplaceTopology topo = model.laplace_topology();
  const int S = c.sizes.test_subjects, K = c.sizes.test_postures;
  if (K < 1) throw InvalidInput("eval budget: postures per subject must be at least 1");
  const std::vector<BodyPart> parts = body_parts(rigged);
  std::vector<int> all_vertices(static_cast<size_t>(rigged.V.rows()));
  std::iota(all_vertices.begin(), all_vertices.end(), 0);

  const auto& pops = populations(c.options.quick);
  std::vector<std::array<Row, kNumRows>> rows(pops.size());
  std::ostringstream csv;
  csv << "population,subject,row,vertex_mean_mm,height_err_mm,waist_err_mm,chest_err_mm,"
         "hip_err_mm\n";
  json subjects = json::array();
  const int total = static_cast<int>(pops.size()) * S;
  int done = 0;
  for (size_t p = 0; p < pops.size(); ++p) {
    c.fit_ours.clothing = pops[p].clothing;
    FitOptions fo = c.fit_ours;
    fo.mode = FitMode::kPostures;
    const Fitter fitter(model, fo);
    for (int k = 0; k < S; ++k) {
      const std::uint64_t seed = c.options.seeds.budget + 100 * p + std::uint64_t(k);
      const ShapeParameters person = sample_population(1, seed, factory.model())[0];
      const bool male = person.macro.gender >= 0.5;
      const std::string name = std::string(pops[p].name) + "_subject" + std::to_string(k);
      ScanSetOptions so = scan_options(c, c.out / "data" / "budget" / name, seed, model.topology);
      so.shape = person;
      so.clothes = pops[p].clothes(male, k);
      generate_scan_set(factory, K, so);
      const ScanSetFiles set = read_scan_set(so.out);
      const std::vector<Mesh> scans = read_meshes(set.scans);
      std::vector<Vertices> posed_truth;
      for (const fs::path& f : set.truth_bodies) posed_truth.push_back(read_mesh(f).V);
      const Vertices truth =
          subject_template(factory, make_subject(factory, person), model.topology).V;
      const Measurements truth_m = measure_standard_posture(truth, model.measurement);
      subjects.push_back({{"population", pops[p].name},
                          {"subject", k},
                          {"seed", seed},
                          {"male", male},
                          {"clothes", so.clothes},
                          {"truth_mm", measurements_mm(truth_m)}});

      // Records one row of this subject: the frame bodies against the posed truth (or a
      // standard-posture body against the truth) and the measurements.
      const auto record = [&](int row, const std::vector<double>& vertex_mm,
                              const Measurements& m) {
        Row& r = rows[p][size_t(row)];
        r.vertex_mm.insert(r.vertex_mm.end(), vertex_mm.begin(), vertex_mm.end());
        const std::array<double, 4> e = measurement_errors_mm(m, truth_m);
        r.measurement_mm.push_back(e);
        csv << pops[p].name << ',' << k << ',' << kRows[row] << ','
            << fmt(sample_stats(vertex_mm).mean);
        for (double x : e) csv << ',' << fmt(x);
        csv << '\n';
      };
      const auto record_run = [&](int row, const std::vector<FrameFit>& frames,
                                  const ShapeEstimate& est) {
        std::vector<double> d;
        for (const FrameFit& f : frames)
          if (f.ok) append(d, to_truth_mm(f.body, posed_truth[size_t(f.index)]));
        record(row, d, est.measurements);
      };

      // The pipeline, both methods (true landmarks given on every scan).
      std::vector<std::string> files = strings(set.scans);
      for (int m : {kOurs, kSscape}) {
        const FitOutcome f = c.fit(m, t, FitMode::kPostures, scans, set.landmarks, name, files);
        if (f.ok) record_run(m == kOurs ? kPipeline : kSscapePipeline, f.run.frames, f.run.shape);
      }

      // The template's best posture per scan: fitted to the true posed body with known
      // correspondence (every vertex), from the similarity of its landmarks.
      std::vector<Posture> best;
      for (const Vertices& T : posed_truth) {
        LandmarkPositions lm;
        for (int q = 0; q < kNumLandmarks; ++q)
          lm.row(q) = T.row(rigged.landmark_vertex[size_t(q)]);
        best.push_back(fit_posture_to_points(rigged, all_vertices, T,
                                             initial_posture_from_landmarks(rigged, lm))
                           .posture);
      }
      try {
        // Steps 3–4 from the best postures.
        std::vector<FrameFit> frames;
        for (int i = 0; i < K; ++i)
          frames.push_back(fitter.fit_frame_from_posture(scans[size_t(i)], i, best[size_t(i)],
                                                         set.landmarks[size_t(i)]));
        const ShapeEstimate est = fitter.restrict(frames, scans);
        record_run(kPosture, frames, est);
        // Step 4 from the true posed bodies.
        for (int i = 0; i < K; ++i) {
          FrameFit& f = frames[size_t(i)];
          f = FrameFit{};
          f.index = i;
          f.ok = true;
          f.posture = best[size_t(i)];
          f.fitted = posed_truth[size_t(i)];
        }
        const ShapeEstimate est_truth = fitter.restrict(frames, scans);
        record_run(kShape, frames, est_truth);
      } catch (const Error& e) {
        c.metrics["failures"].push_back({{"method", "ours"}, {"fit", name}, {"error", e.what()}});
        ++c.result.failed_fits;
      }

      // The un-skinning: the true posed bodies back to the standard posture by the best
      // postures, on the subject's rig as step 4 does (which also removes the root transform;
      // its scale is put back).
      const SubjectRig own = fitter.subject_rig(posed_truth, best, {});
      Vertices unposed_mean = Vertices::Zero(truth.rows(), 3);
      for (int i = 0; i < K; ++i)
        unposed_mean += unskin_at_size(own.rig, own.postures[size_t(i)], posed_truth[size_t(i)]);
      unposed_mean /= double(K);
      record(kUnposing, centred_mm(unposed_mean, truth),
             measure_standard_posture(unposed_mean, model.measurement));

      // The shape space's representation of the truth (no bound), deformed from the truth, at
      // the scale the fit would give it: the truth's own where s comes from the frames
      // (ScaleSource::kUnposedFrames), z's where it comes from the space.
      {
        const double s = fitter.scale_of(truth);
        const Eigen::VectorXd z = model.shape_space.project(truth, topo, s);
        Vertices omega;
        double s_z = 0;
        model.shape_space.reconstruct(z, omega, s_z);
        ReconstructionOptions ro = fo.restriction.reconstruction;
        ro.anchor_weight = 0;
        ro.target_scale = fo.scale_source == ScaleSource::kShapeSpace ? s_z : s;
        ro.average_geodesic_distance = [&](const Vertices& V, const Faces&) {
          return fitter.scale_of(V);
        };
        const Vertices rep = reconstruct_from_coordinates(truth, topo, omega, ro).V;
        record(kShapeSpace, centred_mm(rep, truth),
               measure_standard_posture(rep, model.measurement));
        double mahalanobis2 = 0;
        for (Eigen::Index q = 0; q < z.size(); ++q)
          mahalanobis2 += z[q] * z[q] / model.shape_space.variances[q];
        subjects.back()["truth_mahalanobis2"] = mahalanobis2;
      }
      record(kTruth, std::vector<double>(size_t(truth.rows()), 0.0), truth_m);

      // S-SCAPE's representation: the truth aligned rigidly to its mean, projected onto the PCA.
      {
        const SscapeModel& sm = t.sscape.sscape;
        const Vertices mu = Eigen::Map<const Vertices>(sm.mean.data(), sm.rigged.V.rows(), 3);
        const Eigen::Affine3d A = rigid_alignment(truth, mu);
        const Vertices aligned =
            (truth * A.linear().transpose()).rowwise() + A.translation().transpose();
        const Vertices rep = sm.shape(sm.project(aligned));
        record(kSscapeShapeSpace, to_truth_mm(rep, aligned),
               measure_standard_posture(rep, t.sscape.measurement));
      }
      c.progress("budget", ++done, total);
    }
  }

  c.metrics["subjects"] = subjects;
  c.write_csv("budget_subjects.csv", csv.str());
  json table;
  std::ostringstream summary_csv;
  summary_csv << "population,row,vertex_mean_mm,vertex_p95_mm";
  for (int q = 0; q < 4; ++q)
    summary_csv << ',' << kMeasure[q] << "_mean_mm," << kMeasure[q] << "_sd_mm," << kMeasure[q]
                << "_abs_mm";
  summary_csv << '\n';
  std::ostringstream parts_csv;
  parts_csv << "population,row,part,vertex_mean_mm,vertex_p95_mm\n";
  const auto add = [&](const std::string& pop, const std::array<Row, kNumRows>& r) {
    for (int row = 0; row < kNumRows; ++row) {
      const json j = row_json(r[size_t(row)], parts);
      table[pop][kRows[row]] = j;
      summary_csv << pop << ',' << kRows[row] << ',' << fmt(j["vertex_error_mm"]["mean"]) << ','
                  << fmt(j["vertex_error_mm"]["p95"]);
      for (int q = 0; q < 4; ++q)
        summary_csv << ',' << fmt(j["measurement_error_mm"][kMeasure[q]]["mean"]) << ','
                    << fmt(j["measurement_error_mm"][kMeasure[q]]["sd"]) << ','
                    << fmt(j["measurement_abs_error_mm"][kMeasure[q]]["mean"]);
      summary_csv << '\n';
      for (int q = 0; q < kNumBodyParts; ++q) {
        const json& e = j["vertex_error_by_part_mm"][std::string(kBodyPartNames[size_t(q)])];
        parts_csv << pop << ',' << kRows[row] << ',' << kBodyPartNames[size_t(q)] << ','
                  << fmt(e["mean"]) << ',' << fmt(e["p95"]) << '\n';
      }
    }
  };
  std::array<Row, kNumRows> dressed;
  for (size_t p = 0; p < pops.size(); ++p) {
    add(pops[p].name, rows[p]);
    if (std::string(pops[p].name) == "bare") continue;
    for (int row = 0; row < kNumRows; ++row) {
      Row& d = dressed[size_t(row)];
      const Row& r = rows[p][size_t(row)];
      d.vertex_mm.insert(d.vertex_mm.end(), r.vertex_mm.begin(), r.vertex_mm.end());
      d.measurement_mm.insert(d.measurement_mm.end(), r.measurement_mm.begin(),
                              r.measurement_mm.end());
    }
  }
  add("dressed", dressed);
  c.metrics["rows"] = table;
  c.metrics["per_method"] = {{"ours", table["dressed"]["pipeline"]},
                             {"sscape", table["dressed"]["sscape pipeline"]}};
  json headline;
  for (const char* m : {"pipeline", "sscape pipeline"}) {
    const std::string key = std::string(m) == "pipeline" ? "ours" : "sscape";
    headline[key + "_bare_vertex_mean_mm"] = table["bare"][m]["vertex_error_mm"]["mean"];
    for (int q = 0; q < 4; ++q)
      headline[key + "_dressed_" + kMeasure[q] + "_abs_err_mm"] =
          table["dressed"][m]["measurement_abs_error_mm"][kMeasure[q]]["mean"];
  }
  c.metrics["headline"] = headline;
  c.metrics["row_names"] = std::vector<std::string>(std::begin(kRows), std::end(kRows));
  c.write_csv("budget.csv", summary_csv.str());
  c.write_csv("budget_parts.csv", parts_csv.str());
  c.metrics["protocol"] =
      "both methods trained on all database subjects; per population (bare, two casual suits, a "
      "loose suit) held-out subjects scanned in " +
      std::to_string(K) +
      " postures and fitted jointly with their true landmarks; rows substitute the truth for "
      "one step's output at a time, cumulatively (eval.h, run_budget); vertex errors of the "
      "posed frame bodies against the true posed bodies (pipeline, posture, shape rows) or of "
      "standard-posture bodies against the true one, centroid aligned (unposing, shape space; "
      "S-SCAPE's after rigid alignment to its mean); measurement errors = estimate − truth of "
      "the standard-posture body, the truth measured in the models' topology";
  return c.finish();
}

}  // namespace bodyshape
