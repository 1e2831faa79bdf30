// One self-contained HTML page per evaluation or fit: the plots, tables and renders of a folder
// written by `bodyshape eval` or `bodyshape fit`, opening in a browser offline. Nothing on the
// page refers outside it: CSS is inline, plots and pictures are data: URIs (SVG and PNG
// base64-encoded), and there is no script.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace bodyshape {

/// What a folder holds, decided from its files (detect_report_kind).
enum class ReportKind {
  kEvaluation,  ///< DIR/metrics.json (+ *.csv tables, *.svg / *.png plots): `bodyshape eval`
  kFit,         ///< DIR/result.json with "format": "bodyshape-fit": `bodyshape fit` (docs/FIT.md)
};

const char* to_string(ReportKind k);

struct ReportOptions {
  std::filesystem::path dir;  ///< the evaluation or fit folder
  std::filesystem::path out;  ///< the HTML file; empty = DIR/report.html
  std::string title;          ///< page title; empty = from the folder (see write_report)

  /// CSV tables longer than this many data rows show the first rows and a note (a CSV of
  /// per-vertex distances can have 10⁵ rows; the page must stay light enough to open).
  int max_table_rows = 60;
  /// Numeric arrays in metrics.json / result.json with more elements are summarised
  /// (count, min, mean, max) instead of listed.
  int max_array_items = 8;

  /// Fit folders: how many frames to render with their scan overlaid (evenly spaced over the
  /// frames that succeeded, first and last included); 0 renders the standard posture only.
  int render_frames = 3;
  int render_width = 240;      ///< pixels per view (front and left side by side)
  int render_height = 400;     ///< pixels per view
  float scan_opacity = 0.35f;  ///< of the scan over the estimated body, in [0,1]
  /// Fit folders: the folder the frames' scan paths (result.json, as given to `bodyshape fit`)
  /// are resolved in; a scan is read only if it lies inside this folder or the fit folder.
  /// Empty: the current folder.
  std::filesystem::path scans_dir;

  /// Called before each slow step (rendering one picture): step `done` of `total`, a note.
  std::function<void(int done, int total, const std::string& note)> progress;
};

struct ReportResult {
  ReportKind kind = ReportKind::kEvaluation;
  std::filesystem::path out;  ///< the file written
  std::string title;
  int tables = 0;   ///< HTML tables from data (CSV files, metrics/result sections)
  int plots = 0;    ///< plots embedded (evaluation folders; one per SVG/PNG stem)
  int renders = 0;  ///< pictures rendered (fit folders)
  /// Things the page reports as missing or skipped (a scan file not found, a frame mesh
  /// missing); the page was still written. Empty = complete.
  std::vector<std::string> warnings;
  std::size_t bytes = 0;  ///< size of the page

  bool complete() const { return warnings.empty(); }
  std::string summary() const;
};

/// The kind of `dir`: kEvaluation if it holds metrics.json, kFit if it holds result.json (and
/// no metrics.json). IOError naming the folder if it does not exist or is not a folder;
/// InvalidInput naming it if it holds neither file.
ReportKind detect_report_kind(const std::filesystem::path& dir);

/// Writes the report of options.dir atomically (io/atomic_file.h: a failure leaves no file,
/// and an older report untouched).
///
/// Evaluation folder: the title is metrics.json's "experiment" (or "name", "title") string, else
/// the folder's name; metrics.json becomes tables (scalars as key/value rows, nested objects as
/// sub-sections, objects of flat objects and arrays of flat objects as row × column tables,
/// long numeric arrays summarised); every *.csv of the folder and of its direct sub-folders an
/// HTML table, except a plot's data (NAME.plot.csv beside the plot NAME, io/plot.h), which its
/// figure's caption names; every plot stem (*.svg and/or *.png of the same name) one figure, the
/// SVG if present, else the PNG.
///
/// Fit folder: run summary, measurements, per-frame table (status, landmarks, distance to the
/// scan mean and p95, seconds per stage), total time per stage, and renders (render_meshes) of
/// body_standard.ply and of render_frames frames with their scan (paths from result.json,
/// converted to metres as `bodyshape fit` does) overlaid transparently. A scan or frame file
/// that is missing, or a scan outside scans_dir and the fit folder, is said on the page (and in
/// ReportResult::warnings), not an error; a mesh path of result.json that leads out of the fit
/// folder (absolute, "..", a symbolic link) is an IOError naming result.json.
///
/// Errors: as detect_report_kind; IOError naming the file for an unreadable or malformed
/// metrics.json / result.json / CSV / SVG / PNG; InvalidInput for bad options.
ReportResult write_report(const ReportOptions& options);

}  // namespace bodyshape
