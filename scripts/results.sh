#!/usr/bin/env bash
# Re-measures docs/RESULTS.md: runs the commands its sections name into an output folder and
# renders the document from their outputs (scripts/results.py, Python 3 standard library).
#
#   scripts/results.sh [--out DIR] [--quick] [--only NAME[,NAME...]] [--skip NAME[,NAME...]]
#                      [--doc FILE] [--allow-quick] [--render-only] [--no-render] [--list]
#
#   --out DIR       output folder (default out/results); every section writes DIR/NAME/
#   --quick         the reduced form of every command (minutes instead of hours). The numbers
#                   are checks of the machinery, so by default they are rendered into
#                   DIR/RESULTS.md (a copy of docs/RESULTS.md), never into docs/RESULTS.md
#   --only NAME     run (and render) only these sections, repeatable or comma-separated
#   --skip NAME     run every section but these
#   --doc FILE      the document to render (default docs/RESULTS.md; with --quick DIR/RESULTS.md)
#   --allow-quick   let quick outputs replace sections of docs/RESULTS.md
#   --render-only   run nothing; render from the outputs already in DIR
#   --no-render     run the commands, do not render
#
# Sections (--list gives their titles; their commands are the section_* functions below):
#   accuracy squat e1 e2 e3 e4 coarse bench-proxy bench-full components training measurements demo
#   tests budget
# The full forms of e1..e4, bench-full, training and tests take hours on the 2-core machine.
#
# How the document is updated: each generated section of RESULTS.md sits between
# `<!-- results:NAME -->` and `<!-- /results:NAME -->`. A section is re-rendered only when
# DIR/NAME/section.json (written after its commands) and the output files its renderer needs
# exist; otherwise its existing text is kept, so a partial run never deletes measured numbers.
# Text outside the markers is never touched.
#
# Per section the folder holds: commands.tsv (index, status, start, end, arguments of each),
# stdout-K.txt, stderr-K.txt, time-K.txt (`/usr/bin/time -v`), the command's own outputs
# (metrics.json, bench.json, gtest.json, ...) and section.json (date, commit, machine, load,
# quick). DIR/machine.json records nproc, memory, CPU model, OS, compiler and build type.
#
# The "budget" section is the hook for `bodyshape eval budget`: run like E1..E4, and once it
# writes DIR/budget/metrics.json the renderer fills the `results:budget` markers
# (results.py render_budget: its `rows` per population, or any metrics.json generically). While
# the command fails or is missing, the section's text is kept.
#
# Environment: BODYSHAPE_BUILD_DIR (build). OMP_WAIT_POLICY defaults to passive (DESIGN §12).
# Nothing is built here: the build tree must exist (scripts/setup.sh or scripts/test.sh).
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

OUT=out/results
QUICK=0
ONLY=()
SKIP=()
DOC=""
ALLOW_QUICK=0
RUN=1
RENDER=1
BUILD=${BODYSHAPE_BUILD_DIR:-build}
ALL_SECTIONS=(accuracy squat e1 e2 e3 e4 coarse bench-proxy bench-full components training
  measurements demo tests budget)

usage() { sed -n '2,/^set -uo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
split_names() { tr ',' ' ' <<<"$1"; }

while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --out=*) OUT=${1#*=}; shift ;;
    --quick) QUICK=1; shift ;;
    --only) read -r -a names <<<"$(split_names "$2")"; ONLY+=("${names[@]}"); shift 2 ;;
    --only=*) read -r -a names <<<"$(split_names "${1#*=}")"; ONLY+=("${names[@]}"); shift ;;
    --skip) read -r -a names <<<"$(split_names "$2")"; SKIP+=("${names[@]}"); shift 2 ;;
    --skip=*) read -r -a names <<<"$(split_names "${1#*=}")"; SKIP+=("${names[@]}"); shift ;;
    --doc) DOC=$2; shift 2 ;;
    --doc=*) DOC=${1#*=}; shift ;;
    --allow-quick) ALLOW_QUICK=1; shift ;;
    --render-only) RUN=0; shift ;;
    --no-render) RENDER=0; shift ;;
    --list) exec python3 scripts/results.py sections ;;
    -h|--help) usage; exit 0 ;;
    *) echo "results.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

is_section() { local s; for s in "${ALL_SECTIONS[@]}"; do [ "$s" = "$1" ] && return 0; done; return 1; }
for s in "${ONLY[@]}" "${SKIP[@]}"; do
  is_section "$s" || { echo "results.sh: no section '$s' (sections: ${ALL_SECTIONS[*]})" >&2; exit 2; }
done
SECTIONS=()
for s in "${ALL_SECTIONS[@]}"; do
  if [ ${#ONLY[@]} -gt 0 ]; then
    keep=0; for o in "${ONLY[@]}"; do [ "$o" = "$s" ] && keep=1; done
  else
    keep=1
  fi
  for o in "${SKIP[@]}"; do [ "$o" = "$s" ] && keep=0; done
  [ $keep = 1 ] && SECTIONS+=("$s")
done

mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
B="$BUILD"
BS="$B/bodyshape"
TESTS="$B/bodyshape_tests"
BENCH="$B/bodyshape_bench"

# --- running one section ---------------------------------------------------------------
CUR=""       # section being run
CUR_K=0      # index of its next command
CUR_FAIL=0   # first non-zero status of its commands

begin_section() {
  CUR=$1; CUR_K=0; CUR_FAIL=0
  case "$CUR" in ''|*/*|.*) echo "results.sh: bad section name" >&2; exit 2 ;; esac
  rm -rf "${OUT:?}/$CUR"
  mkdir -p "$OUT/$CUR"
  : >"$OUT/$CUR/commands.tsv"
  python3 scripts/results.py begin "$OUT" "$CUR" --quick "$QUICK"
  echo "results.sh: [$CUR] $(date -u +%FT%TZ) start" >&2
}

# run CMD... : runs one command of the current section (skipped after a failure), timed by
# /usr/bin/time -v when it exists; its stdout, stderr and times go to DIR/SECTION/*-K.txt.
run() {
  local k=$CUR_K dir="$OUT/$CUR" start end status words
  CUR_K=$((CUR_K + 1))
  words=$(IFS=$'\x1f'; echo "$*")  # the arguments, unit-separated (results.py quotes them)
  if [ "$CUR_FAIL" != 0 ]; then
    printf '%s\t%s\t%s\t%s\t%s\n' "$k" skipped "" "" "$words" >>"$dir/commands.tsv"
    return 0
  fi
  echo "results.sh: [$CUR] $*" >&2
  start=$(date +%s.%N)
  if [ -x /usr/bin/time ]; then
    /usr/bin/time -v -o "$dir/time-$k.txt" "$@" >"$dir/stdout-$k.txt" 2>"$dir/stderr-$k.txt"
  else
    "$@" >"$dir/stdout-$k.txt" 2>"$dir/stderr-$k.txt"
  fi
  status=$?
  end=$(date +%s.%N)
  printf '%s\t%s\t%s\t%s\t%s\n' "$k" "$status" "$start" "$end" "$words" >>"$dir/commands.tsv"
  if [ "$status" != 0 ]; then
    CUR_FAIL=$status
    echo "results.sh: [$CUR] exit status $status (see $dir/stderr-$k.txt)" >&2
  fi
}

end_section() {
  python3 scripts/results.py finish "$OUT" "$CUR" --status "$CUR_FAIL"
  echo "results.sh: [$CUR] $(date -u +%FT%TZ) done, status $CUR_FAIL" >&2
}

need() {
  [ -x "$1" ] && return 0
  echo "results.sh: [$CUR] $1 missing: build first (scripts/setup.sh or scripts/test.sh)" >&2
  CUR_FAIL=127
  return 1
}

q() { [ "$QUICK" = 1 ]; }

# --- the sections: the commands each names (quick form second) ----------------------------
section_accuracy() {
  need "$TESTS" || return
  local filter='FitAccuracy.Bare*:FitAccuracy.Dressed*:Pipeline.*'
  q && filter='FitAccuracy.BareBodyOneFrameProxy*:Pipeline.BareBody*'
  run "$TESTS" --gtest_filter="$filter" --gtest_output="json:$OUT/accuracy/gtest.json"
}

section_squat() {
  need "$TESTS" || return
  if q; then
    run "$TESTS" --gtest_filter='FitAccuracy.SquatThirtyOneFramesTrackedWithoutDrift*' \
      --gtest_output="json:$OUT/squat/gtest.json"
  else
    run "$TESTS" --gtest_also_run_disabled_tests --gtest_filter='FitAccuracy.*Squat*' \
      --gtest_output="json:$OUT/squat/gtest.json"
  fi
}

section_eval() {  # e1..e4 (and budget): bodyshape eval NAME, metrics.json in DIR/NAME
  local name=$1 experiment=$2
  need "$BS" || return
  local extra=()
  q && extra=(--quick)
  run "$BS" --quiet eval "$experiment" --out "$OUT/$name" --model-cache "$OUT/models" "${extra[@]}"
}

section_coarse() {  # E3 and E4 on decimated scans, metrics.json in DIR/coarse/e3 and e4
  need "$BS" || return
  local extra=()
  q && extra=(--quick)
  for e in E3 E4; do
    run "$BS" --quiet eval "$e" --decimate 10000 --out "$OUT/coarse/${e,,}" \
      --model-cache "$OUT/models" "${extra[@]}"
  done
}

section_bench() {  # bench-proxy, bench-full: bodyshape bench fit, bench.json in DIR/NAME
  local name=$1 resolution=$2
  need "$BS" || return
  local extra=(--frames 31)
  if q; then
    if [ "$resolution" = full ]; then extra=(--frames 2 --subjects 4 --postures 2);
    else extra=(--frames 3 --subjects 6 --postures 2); fi
  fi
  run "$BS" --quiet bench fit --out "$OUT/$name" --resolution "$resolution" "${extra[@]}"
}

section_components() {
  need "$BENCH" || return
  local filter='ReadBaseObj|PlyRoundTrip|ShapeOneBody|PoseFullBody|Skin17|TorsoPen|FitGarment|TruncatedMarch|DiskDescriptors|FullMarch|Encode|HumanEnergy|Project|ScannerRayCast|ScannerFusion|LoadModel|PostureNormal|PostureTo|NearestNeighbours|BoneHeat|Sscape'
  local min=0.05
  if q; then filter='ReadBaseObj|ShapeOneBody|Skin17|FullMarch|Encode|HumanEnergy'; min=0.01; fi
  run "$BENCH" --benchmark_min_time="$min" --benchmark_filter="$filter" \
    --benchmark_out="$OUT/components/bench.json" --benchmark_out_format=json
}

section_training() {
  need "$BS" || return
  local d="$OUT/training"
  if q; then
    run "$BS" --quiet synth database --out "$d/db-quick" --subjects 4 --postures 2 \
      --resolution proxy:female1605
    run "$BS" --quiet train --database "$d/db-quick" --out "$d/db-quick.npz"
  else
    run "$BS" --quiet synth database --out "$d/db-default"
    run "$BS" --quiet synth database --out "$d/db-6x3" --subjects 6 --postures 3
    run "$BS" --quiet train --database "$d/db-6x3" --out "$d/db-6x3.npz"
    run "$BS" --quiet train --database "$d/db-default" --out "$d/db-default.npz"
  fi
}

section_measurements() {
  need "$TESTS" || return
  if q; then
    run "$TESTS" --gtest_filter='MeasureScan.*' --gtest_output="json:$OUT/measurements/gtest.json"
  else
    run "$TESTS" --gtest_also_run_disabled_tests \
      --gtest_filter='Unpose.*:MeasureScan.*:Scanner.DressedMakeHumanBodyLiesInsideItsScan' \
      --gtest_output="json:$OUT/measurements/gtest.json"
  fi
}

section_demo() {
  need "$BS" || return
  local extra=()
  q && extra=(--frames 2)
  run "$BS" demo --out "$OUT/demo/out" "${extra[@]}"
}

section_tests() {
  need "$TESTS" || return
  local extra=()
  # quick: the parsers and file handling (the sanitizer pass's suites), seconds instead of hours
  q && extra=(-R '^(Obj|Ply|MeshIo|Npz|AtomicFile|OutputFolder|Assets|Topology|Bvh|MakeHumanTarget|ProxyReader)[A-Za-z0-9_]*\.')
  run ctest --test-dir "$B" -j "$(nproc)" --output-junit "$OUT/tests/junit.xml" "${extra[@]}"
}

run_section() {
  begin_section "$1"
  case "$1" in
    accuracy) section_accuracy ;;
    squat) section_squat ;;
    e1|e2|e3|e4) section_eval "$1" "E${1#e}" ;;
    budget) section_eval budget budget ;;
    coarse) section_coarse ;;
    bench-proxy) section_bench bench-proxy proxy:female1605 ;;
    bench-full) section_bench bench-full full ;;
    components) section_components ;;
    training) section_training ;;
    measurements) section_measurements ;;
    demo) section_demo ;;
    tests) section_tests ;;
  esac
  end_section
}

# --- main -------------------------------------------------------------------------------
status=0
if [ "$RUN" = 1 ]; then
  python3 scripts/results.py machine "$OUT" --build "$B" || exit 1
  for s in "${SECTIONS[@]}"; do
    run_section "$s"
    [ "$CUR_FAIL" != 0 ] && status=1
  done
fi

if [ "$RENDER" = 1 ]; then
  if [ -z "$DOC" ]; then
    if [ "$QUICK" = 1 ]; then
      DOC="$OUT/RESULTS.md"
      [ -f "$DOC" ] || cp docs/RESULTS.md "$DOC"
    else
      DOC=docs/RESULTS.md
    fi
  fi
  args=(render "$OUT" --doc "$DOC" --root "$ROOT")
  [ "$ALLOW_QUICK" = 1 ] && args+=(--allow-quick)
  for s in "${ONLY[@]}"; do args+=(--only "$s"); done
  python3 scripts/results.py "${args[@]}" || status=1
fi
exit "$status"
