#!/usr/bin/env python3
"""Renders docs/RESULTS.md from the outputs of scripts/results.sh (Python 3 standard library).

    results.py sections                          list the sections and their commands
    results.py machine OUT [--build DIR]         write OUT/machine.json
    results.py begin OUT NAME [--quick 0|1]      write OUT/NAME/begin.json (date, load)
    results.py finish OUT NAME [--status N]      write OUT/NAME/section.json (the "done" mark)
    results.py render OUT [--doc FILE] [--root DIR] [--only NAME]... [--allow-quick]

A generated section of the document sits between `<!-- results:NAME -->` and
`<!-- /results:NAME -->`. `render` replaces the text between the markers of NAME only when
OUT/NAME/section.json exists and the renderer finds the output files it needs; otherwise the
section keeps its text (a partial run never deletes measured numbers). Quick outputs
(`results.sh --quick`) are not rendered into docs/RESULTS.md unless --allow-quick is given.
Images a section shows are copied into the `img/` folder beside the document.

Adding a section (e.g. "budget", the hook for `bodyshape eval budget`): give results.sh a
command for it, and here a function `render_NAME(ctx) -> str` registered in SECTIONS; until
then `render_budget` renders any metrics.json generically (status, headline, per-method
statistics), so the first run of the new command already fills its markers.
"""

import argparse
import csv
import datetime as dt
import io
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile

# ----------------------------------------------------------------------------------------------
# Records


def now_utc():
    return dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(obj, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def sh(args, cwd=None):
    try:
        return subprocess.run(args, cwd=cwd, capture_output=True, text=True, check=False)
    except OSError:
        return None


def machine_info(build):
    info = {"nproc": os.cpu_count()}
    r = sh(["nproc"])
    if r and r.returncode == 0:
        info["nproc"] = int(r.stdout.strip())
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    info["memory_gib"] = round(int(line.split()[1]) / 1024 / 1024, 1)
    except OSError:
        pass
    cpu = None
    r = sh(["lscpu"])
    if r and r.returncode == 0:
        for line in r.stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
                break
    if not cpu:
        try:
            with open("/proc/cpuinfo") as f:
                for line in f:
                    if line.startswith("model name"):
                        cpu = line.split(":", 1)[1].strip()
                        break
        except OSError:
            pass
    info["cpu"] = cpu or "unknown"
    try:
        with open("/etc/os-release") as f:
            for line in f:
                if line.startswith("PRETTY_NAME="):
                    info["os"] = line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    cache = os.path.join(build, "CMakeCache.txt")
    if os.path.exists(cache):
        with open(cache, errors="replace") as f:
            for line in f:
                if line.startswith("CMAKE_BUILD_TYPE:"):
                    info["build_type"] = line.split("=", 1)[1].strip()
                elif line.startswith("CMAKE_CXX_COMPILER:"):
                    cxx = line.split("=", 1)[1].strip()
                    r = sh([cxx, "--version"])
                    if r and r.returncode == 0 and r.stdout:
                        info["compiler"] = r.stdout.splitlines()[0]
    info["omp_wait_policy"] = os.environ.get("OMP_WAIT_POLICY", "")
    return info


def git_commit(root):
    r = sh(["git", "rev-parse", "HEAD"], cwd=root)
    if not r or r.returncode != 0:
        return {"commit": "unknown", "dirty": None}
    # diff-index compares without refreshing (or writing) the index.
    d = sh(["git", "diff-index", "--quiet", "HEAD", "--"], cwd=root)
    return {"commit": r.stdout.strip(), "dirty": bool(d and d.returncode != 0)}


def load_average():
    try:
        with open("/proc/loadavg") as f:
            return float(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def cmd_machine(a):
    os.makedirs(a.out, exist_ok=True)
    m = machine_info(a.build)
    m["date"] = now_utc()
    write_json(os.path.join(a.out, "machine.json"), m)


def cmd_begin(a):
    d = os.path.join(a.out, a.name)
    os.makedirs(d, exist_ok=True)
    write_json(os.path.join(d, "begin.json"),
               {"start": now_utc(), "load_average": load_average(), "quick": a.quick == 1})


def read_commands(d):
    out = []
    path = os.path.join(d, "commands.tsv")
    if not os.path.exists(path):
        return out
    with open(path, encoding="utf-8") as f:
        for line in f:
            parts = line.rstrip("\n").split("\t", 4)
            if len(parts) < 5:
                continue
            k, status, start, end, cmd = parts
            args = cmd.split("\x1f")
            c = {"index": int(k), "args": args, "command": " ".join(shlex.quote(a) for a in args),
                 "status": status}
            try:
                c["wall_seconds"] = float(end) - float(start)
            except ValueError:
                pass
            c.update(parse_time_file(os.path.join(d, "time-%s.txt" % k)))
            out.append(c)
    return out


def parse_time_file(path):
    """The numbers of `/usr/bin/time -v`."""
    r = {}
    if not os.path.exists(path):
        return r
    with open(path, errors="replace") as f:
        for line in f:
            line = line.strip()
            if line.startswith("Maximum resident set size"):
                r["peak_rss_mib"] = int(line.rsplit(":", 1)[1]) / 1024
            elif line.startswith("User time"):
                r["user_seconds"] = float(line.rsplit(":", 1)[1])
            elif line.startswith("System time"):
                r["system_seconds"] = float(line.rsplit(":", 1)[1])
            elif line.startswith("Elapsed (wall clock)"):
                t = line.rsplit(": ", 1)[1].split(":")
                s = 0.0
                for p in t:
                    s = s * 60 + float(p)
                r["wall_seconds_time"] = s
    return r


def cmd_finish(a):
    d = os.path.join(a.out, a.name)
    begin = read_json(os.path.join(d, "begin.json")) if os.path.exists(
        os.path.join(d, "begin.json")) else {}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    mpath = os.path.join(a.out, "machine.json")
    rec = {
        "section": a.name,
        "start": begin.get("start"),
        "end": now_utc(),
        "load_average": begin.get("load_average"),
        "quick": begin.get("quick", False),
        "status": a.status,
        "commands": read_commands(d),
        "machine": read_json(mpath) if os.path.exists(mpath) else {},
    }
    rec.update(git_commit(root))
    write_json(os.path.join(d, "section.json"), rec)


# ----------------------------------------------------------------------------------------------
# Formatting


class Missing(Exception):
    """A section's outputs are not there: keep its text."""


def f1(x, nd=1, sign=False):
    if x is None or (isinstance(x, float) and x != x):
        return "–"
    s = ("%+." if sign else "%.") + str(nd) + "f"
    return (s % x).replace("-", "−")


def wrap(text, width=100):
    """A paragraph wrapped like the hand-written text of the document."""
    return textwrap.fill(text, width, break_long_words=False, break_on_hyphens=False)


def wrap_long_lines(text, width=100):
    """Wraps the prose lines of a rendered section (not tables, code, pictures or HTML)."""
    out, fence = [], False
    for line in text.split("\n"):
        if line.startswith("```"):
            fence = not fence
        if fence or len(line) <= width or line.startswith(("|", "```", "![", "<", "#", "    ")):
            out.append(line)
        elif line.startswith("- "):
            out.append(textwrap.fill(line, width, subsequent_indent="  ",
                                     break_long_words=False, break_on_hyphens=False))
        else:
            out.append(wrap(line, width))
    return "\n".join(out)


def span(values, nd=0, unit=" s"):
    """min–max of a list (one value if they agree at this precision)."""
    lo, hi = f1(min(values), nd), f1(max(values), nd)
    return (lo if lo == hi else lo + "–" + hi) + unit


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


def hms(seconds):
    if seconds is None:
        return "–"
    s = int(round(seconds))
    h, s = divmod(s, 3600)
    m, s = divmod(s, 60)
    return "%d:%02d:%02d" % (h, m, s) if h else "%d:%02d" % (m, s)


class Ctx:
    def __init__(self, out, name, doc, root):
        self.out, self.name, self.doc, self.root = out, name, doc, root
        self.dir = os.path.join(out, name)
        p = os.path.join(self.dir, "section.json")
        if not os.path.exists(p):
            raise Missing("no %s" % p)
        self.rec = read_json(p)

    def path(self, *parts):
        return os.path.join(self.dir, *parts)

    def need(self, *parts):
        p = self.path(*parts)
        if not os.path.exists(p):
            raise Missing("no %s" % p)
        return p

    def json(self, *parts):
        return read_json(self.need(*parts))

    def stdout(self, k=0):
        p = self.path("stdout-%d.txt" % k)
        return open(p, errors="replace").read() if os.path.exists(p) else ""

    def rel(self, path):
        """A path as the reader would type it: relative to the repository if inside it."""
        path = os.path.abspath(path)
        if path.startswith(self.root + os.sep):
            return os.path.relpath(path, self.root)
        return path

    def command_text(self, c):
        """The command as run, repository paths relative (the reader runs it from the root)."""
        return c["command"].replace(self.root + os.sep, "")

    def provenance(self):
        """The line every generated section starts with: date, machine, commit, commands."""
        r, m = self.rec, self.rec.get("machine", {})
        date = (r.get("start") or r.get("end") or "")[:10]
        mach = "%s cores (%s), %s GiB" % (m.get("nproc", "?"), m.get("cpu", "?"),
                                          m.get("memory_gib", "?"))
        extra = []
        if m.get("os"):
            extra.append(m["os"])
        if m.get("compiler"):
            cv = m["compiler"]
            extra.append(("Clang " if "clang" in cv.lower() else "GCC ") + cv.split()[-1])
        if m.get("build_type"):
            extra.append(m["build_type"] + " build")
        commit = r.get("commit", "unknown")[:7] + (" with uncommitted changes" if r.get("dirty")
                                                   else "")
        load = r.get("load_average")
        timing = []
        for c in r.get("commands", []):
            if c.get("status") == "skipped":
                timing.append("command %d skipped (an earlier one failed)" % (c["index"] + 1))
                continue
            t = "%s wall" % hms(c.get("wall_seconds_time", c.get("wall_seconds")))
            if "peak_rss_mib" in c:
                t += ", peak RSS %d MiB" % round(c["peak_rss_mib"])
            if c.get("status") not in ("0", 0):
                t += ", **exit status %s**" % c.get("status")
            timing.append(t)
        # The document's own machine (its opening paragraph) is named, not described again.
        usual = (m.get("nproc") == 2 and m.get("build_type") == "Release" and
                 m.get("omp_wait_policy") == "passive" and
                 "Debian GNU/Linux 12" in (m.get("os") or "") and
                 (m.get("compiler") or "").split()[-1:] == ["12.2.0"])
        if usual:
            where = "the machine above (%s)" % m.get("cpu", "?")
        else:
            where = "machine: %s%s; `OMP_WAIT_POLICY=%s`" % (
                mach, (" (" + ", ".join(extra) + ")") if extra else "",
                m.get("omp_wait_policy") or "unset")
        text = ("Measured %s%s by `scripts/results.sh%s --only %s`; commit %s; %s; load average %s "
                "at the start." % (
                    date, " (**quick form**)" if r.get("quick") else "",
                    " --quick" if r.get("quick") else "", self.name, commit, where,
                    f1(load, 2) if load is not None else "?"))
        if timing:
            text += (" Time: " if len(timing) == 1 else " Times, command by command: ") + \
                "; ".join(timing) + "."
        lines = [wrap(text), "", "```sh"]
        for c in r.get("commands", []):
            lines.append(self.command_text(c))
        lines += ["```", ""]
        return "\n".join(lines)

    def image(self, src_name, doc_name, alt):
        """Copies OUT/NAME/src_name into img/ beside the document; returns the Markdown."""
        src = self.path(src_name)
        if not os.path.exists(src):
            return ""
        img_dir = os.path.join(os.path.dirname(os.path.abspath(self.doc)), "img")
        os.makedirs(img_dir, exist_ok=True)
        shutil.copyfile(src, os.path.join(img_dir, doc_name))
        return "![%s](img/%s)" % (alt, doc_name)


# ----------------------------------------------------------------------------------------------
# Evaluations (bodyshape eval: metrics.json, docs/EVAL.md)

METHODS = (("ours", "ours"), ("sscape", "S-SCAPE"))


def eval_intro(ctx, m):
    quick = m.get("options", {}).get("quick")
    sizes = m.get("options", {}).get("sizes", {})
    lines = [ctx.provenance()]
    s = "Status %s, %d fits (%d failed), %s s in all; resolution %s; sizes: %s." % (
        m.get("status", "?"), m.get("fits", 0), m.get("failed_fits", 0), f1(m.get("seconds"), 0),
        m.get("options", {}).get("resolution", "?"),
        ", ".join(("voxel %s m" % v) if k == "voxel_m" else "%s %s" % (k.replace("_", " "), v)
                  for k, v in sizes.items() if v))
    if quick:
        s += " Quick form: the numbers check the machinery, they are not results."
    lines.append(s)
    for tag, t in m.get("models", {}).items():
        o, ss = t.get("ours", {}), t.get("sscape", {})
        lines.append(
            "Models (`%s`%s): ours %s meshes, %s components, %s %% of the variance, trained in "
            "%s s; S-SCAPE %s standard-posture meshes, %s components, %s %%, %s s." % (
                tag, ", from the cache" if t.get("cached") else "", o.get("num_meshes"),
                o.get("components"), f1(100 * o.get("explained_variance", 0)),
                f1(o.get("train_seconds")), ss.get("num_meshes"), ss.get("components"),
                f1(100 * ss.get("explained_variance", 0)), f1(ss.get("train_seconds"))))
    for fl in m.get("failures", [])[:5]:
        lines.append("Failed: %s %s: %s" % (fl.get("method"), fl.get("fit"), fl.get("error")))
    return lines[0] + "\n" + wrap(" ".join(lines[1:])) + "\n"


def render_e1(ctx):
    m = ctx.json("metrics.json")
    pm = m["per_method"]
    rows = []
    v = {k: pm[k]["vertex_error_mm"] for k, _ in METHODS}
    rows.append(["mean (%d vertices)" % v["ours"].get("count", 0)] +
                [f1(v[k]["mean"], 2) for k, _ in METHODS])
    rows.append(["median / 95 % / max"] + ["%s / %s / %s" % (
        f1(v[k]["median"], 2), f1(v[k]["p95"], 1), f1(v[k]["max"], 0)) for k, _ in METHODS])
    # Per posture, from e1_fits.csv.
    per = {}
    fits = {}
    p = ctx.path("e1_fits.csv")
    if os.path.exists(p):
        with open(p, newline="") as f:
            for r in csv.DictReader(f):
                if r.get("status") != "ok" or not r.get("mean_mm"):
                    continue
                per.setdefault(r["method"], {}).setdefault(int(r["posture"]), []).append(
                    float(r["mean_mm"]))
                fits.setdefault((r["subject"], r["posture"]), {})[r["method"]] = float(r["mean_mm"])
    if per:
        postures = sorted(set().union(*[set(d) for d in per.values()]))
        rows.append(["mean per fit, posture " + " / ".join(
            "%d%s" % (q, " (standard)" if q == 0 else "") for q in postures)] + [
            " / ".join(f1(sum(per.get(k, {}).get(q, [])) / len(per[k][q]), 2)
                       if per.get(k, {}).get(q) else "–" for q in postures) for k, _ in METHODS])
        both = [d for d in fits.values() if "ours" in d and "sscape" in d]
        closer = sum(1 for d in both if d["ours"] < d["sscape"])
        rows.append(["fits where ours is closer", "%d of %d" % (closer, len(both)), ""])
    out = [eval_intro(ctx, m), table(
        ["distance of result vertices to their true vertices (mm)", "ours", "S-SCAPE"], rows), ""]
    name = "eval_e1_cumulative_%s.svg" % ("quick" if m["options"].get("quick") else "full")
    img = ctx.image("e1_cumulative.svg", name, "E1 cumulative distribution")
    if img:
        out += [img, ""]
    return "\n".join(out)


def render_e2(ctx):
    m = ctx.json("metrics.json")
    pm = m["per_method"]
    cols = [(k, mode) for k, _ in METHODS for mode in ("single", "joint")]
    header = [""] + ["%s, %s" % (dict(METHODS)[k], mode) for k, mode in cols]
    d = [pm[k][mode]["distance_to_scan_mm"] for k, mode in cols]
    rows = [["distance to the scan, mean / median / 95 % (mm)"] + [
        "%s / %s / %s" % (f1(x["mean"], 2), f1(x["median"], 2), f1(x["p95"], 1)) for x in d]]
    for q in ("height", "chest", "waist", "hip"):
        rows.append(["%s error, mean ± sd (mm)" % q] + [
            "%s ± %s" % (f1(pm[k][mode]["measurement_error_mm"][q]["mean"], 1, True),
                         f1(pm[k][mode]["measurement_error_mm"][q]["sd"]))
            for k, mode in cols])
    out = [eval_intro(ctx, m), table(header, rows), "",
           "(errors = estimate − truth of the standard-posture body; joint: a subject's "
           "postures together.)", ""]
    curve = m.get("postures_curve_subject0", [])
    if curve:
        crow = []
        for r in curve:
            crow.append([str(r.get("postures"))] + [
                " / ".join(f1(r.get(k, {}).get(q), 1, True)
                           for q in ("height", "chest", "waist", "hip")) for k, _ in METHODS])
        out += ["Subject 0 against the number of postures fitted jointly (errors, mm):", "",
                table(["postures", "ours: height / chest / waist / hip",
                       "S-SCAPE: height / chest / waist / hip"], crow), ""]
    for stem, alt in (("e2_cumulative", "E2 cumulative distance to the scan"),
                      ("e2_measurements", "E2 measurement errors"),
                      ("e2_postures_curve", "E2 error against the number of postures")):
        img = ctx.image(stem + ".svg", "eval_%s%s.svg" % (
            stem, "_quick" if m["options"].get("quick") else ""), alt)
        if img:
            out.append(img)
    out.append("")
    return "\n".join(out)


def render_e3(ctx):
    m = ctx.json("metrics.json")
    pm = m["per_method"]
    conds = [(c.get("name"), c.get("name")) for c in m.get("conditions", [])] or [
        (c, c) for c in ("clean", "gaussian", "outliers", "holes")]
    title = {"clean": "no noise", "gaussian": "Gaussian noise", "outliers": "outliers",
             "holes": "holes"}
    header = ["mm", "ours: distance, mean ± sd", "drift", "truth error", "truth drift",
              "predicted / fitted landmarks", "S-SCAPE: distance", "drift", "truth error",
              "truth drift"]
    rows = []
    for c, _ in conds:
        o, s = pm["ours"][c], pm["sscape"][c]
        rows.append([
            title.get(c, c),
            "%s ± %s" % (f1(o["distance_to_clean_mm"]["mean"], 2),
                         f1(o["distance_to_clean_mm"]["sd"], 2)),
            f1(o["drift_mm"]["max"], 2), f1(o["truth_error_mm_per_frame_mean"]["mean"]),
            f1(o["truth_error_drift_mm"]["max"]),
            "%s / %s" % (f1(o["landmark_error_mm"]["mean"]),
                         f1(o["fitted_landmark_error_mm"]["mean"])),
            "%s ± %s" % (f1(s["distance_to_clean_mm"]["mean"], 2),
                         f1(s["distance_to_clean_mm"]["sd"], 2)),
            f1(s["drift_mm"]["max"], 2), f1(s["truth_error_mm_per_frame_mean"]["mean"]),
            f1(s["truth_error_drift_mm"]["max"])])
    n = m["options"]["sizes"].get("frames", 0)
    secs = []
    for k, name in METHODS:
        t = [pm[k][c].get("seconds") for c, _ in conds if pm[k][c].get("seconds") is not None]
        if t:
            secs.append("%s %s" % (name, span(t)))
    failed = sum(pm[k][c].get("frames_failed", 0) for k, _ in METHODS for c, _ in conds)
    out = [eval_intro(ctx, m), table(header, rows), "",
           "Means over the %d frames: distance of every result vertex to the closest point of the "
           "uncorrupted scan (the paper's measure); truth error: to its true vertex; drift: the "
           "largest |e(i) − e(N+1−i)| of the per-frame means. Frames failed: %d. Fitting time "
           "per sequence: %s." % (n, failed, ", ".join(secs)), ""]
    q = "_quick" if m["options"].get("quick") else ""
    for k, name in METHODS:
        img = ctx.image("e3_%s_per_frame.svg" % k, "eval_e3_%s_per_frame_%d%s.svg" % (k, n, q),
                        "E3, %s, per frame" % name)
        if img:
            out.append(img)
    out.append("")
    return "\n".join(out)


def scan_vertex_mean(folder):
    """Mean vertices per scan of a generated scan set (truth/subject.json), or None."""
    p = os.path.join(folder, "truth", "subject.json")
    if not os.path.exists(p):
        return None
    n = [f["scan_vertices"] for f in read_json(p).get("frames", [])]
    return sum(n) / len(n) if n else None


def render_coarse(ctx):
    """E3 and E4 on scans decimated to a real capture's size, beside the E3/E4 sections' fused
    scans (rendered from OUT/e3 and OUT/e4 when they exist)."""
    runs = {}
    for e in ("e3", "e4"):
        fused = os.path.join(ctx.out, e, "metrics.json")
        runs[e] = (ctx.json(e, "metrics.json"), read_json(fused) if os.path.exists(fused) else None)
    m3 = runs["e3"][0]
    target = m3["options"]["sizes"].get("scan_vertices")
    rows = []
    for e, conds in (("e3", ("clean", "holes")),
                     ("e4", [s["sequence"] for s in runs["e4"][0].get("subjects", [])])):
        coarse, fused = runs[e]
        for c in conds:
            nv = [scan_vertex_mean(os.path.join(d, "data", e, c))
                  for d in (os.path.join(ctx.out, e), ctx.path(e))]
            r = ["E%s %s" % (e[1], E4_TITLE.get(c, c) if e == "e4" else c),
                 "%s → %s" % (f1(nv[0] / 1000), f1(nv[1] / 1000)) if nv[0] and nv[1] else ""]

            def stat(mm, k, key):
                v = (mm or {}).get("per_method", {}).get(k, {}).get(c, {}).get(key, {})
                return v.get("per_frame_mean", v).get("mean")
            for k, key in (("ours", "truth_error_mm_per_frame_mean"),
                           ("sscape", "truth_error_mm_per_frame_mean"),
                           ("ours", "fitted_landmark_error_mm")):
                r.append("%s → %s" % (f1(stat(fused, k, key)), f1(stat(coarse, k, key))))
            r.append(e4_measurement_errors(coarse["per_method"], "ours", c) if e == "e4" else "")
            rows.append(r)
    out = [ctx.provenance(),
           wrap("E3 and E4, every scan decimated to at most %s vertices (`--decimate`), beside "
                "the fused scans." % target), "",
           table(["", "k vertices per scan, fused → decimated",
                  "ours: truth error (mm), fused → decimated", "S-SCAPE",
                  "ours: fitted landmarks", "ours decimated: height / chest / waist / hip (mm)"],
                 rows), ""]
    return "\n".join(out)


BODY_PARTS = ("head", "torso", "upper_arm", "forearm", "hand", "thigh", "shin", "foot")
E4_TITLE = {"walk": "walk", "kick": "kick", "dance": "dance", "dress": "dance in a dress"}


def e4_measurement_errors(pm, k, mo):
    e = pm[k].get(mo, {}).get("measurement_error_mm", {})
    vals = []
    for q in ("height", "chest", "waist", "hip"):
        x = e.get(q)
        vals.append(f1(x["mean"] if isinstance(x, dict) else x, 0, True))
    return " / ".join(vals)


def render_e4(ctx):
    m = ctx.json("metrics.json")
    pm = m["per_method"]
    motions = [s["sequence"] for s in m.get("subjects", [])]
    header = ["", "ours: truth error per frame (mm)", "inside the scan",
              "landmarks: step 1 / fitted, mean (worst)",
              "height / chest / waist / hip error (mm)", "S-SCAPE: truth error", "inside",
              "landmarks", "height / chest / waist / hip"]
    rows = []
    for mo in motions + ["all"]:
        r = [E4_TITLE.get(mo, mo) if mo != "all" else "**all**"]
        for k, _ in METHODS:
            d = pm[k].get(mo, {})
            lm = " / ".join("%s (%s)" % (f1(d[w]["per_frame_mean"]["mean"]), f1(d[w]["worst"], 0))
                            for w in ("landmark_error_mm", "fitted_landmark_error_mm")
                            ) if mo != "all" else ""
            r += [f1(d.get("truth_error_mm_per_frame_mean", {}).get("mean")),
                  f1(d.get("inside_percent", {}).get("mean")) + " %", lm,
                  e4_measurement_errors(pm, k, mo)]
        rows.append(r)
    # Where the body leaves the clothes: per body part, the share of result vertices outside.
    parts = [q for q in BODY_PARTS
             if q in pm["ours"].get(motions[-1], {}).get("outside_percent_by_part", {})]
    prow = [[E4_TITLE.get(mo, mo)] +
            [" / ".join(f1(pm[k].get(mo, {}).get("outside_percent_by_part", {}).get(q))
                        for k, _ in METHODS) for q in parts] for mo in motions]
    secs = []
    for k, name in METHODS:
        t = [pm[k][mo].get("seconds") for mo in motions if pm[k].get(mo, {}).get("seconds")]
        if t:
            secs.append("%s %s" % (name, span(t)))
    tol = f1(1000 * m["options"].get("inside_tolerance_m", 0.005), 0)
    out = [eval_intro(ctx, m), table(header, rows), "",
           "(\"inside\": share of result vertices at most %s mm outside the scan; landmarks: "
           "distance to the true ones of step 1's and of the fitted body's landmarks on frames "
           "2–%s, the mean over frames and landmarks and the worst single one, mm. Fitting time per sequence: %s.) Where the body leaves the clothes, %% of each part's vertices more "
           "than %s mm outside the scan over all frames, ours / S-SCAPE:" % (
               tol, m["options"]["sizes"].get("frames"), ", ".join(secs), tol), "",
           table(["%"] + [q.replace("_", " ") for q in parts], prow), ""]
    q = "_quick" if m["options"].get("quick") else ""
    for stem, alt in (("e4_truth_error", "E4 truth error per frame"),
                      ("e4_inside", "E4 share inside the scan"),
                      ("e4_measurements", "E4 measurement errors")):
        img = ctx.image(stem + ".svg", "eval_%s%s.svg" % (stem, q), alt)
        if img:
            out.append(img)
    out.append("")
    return "\n".join(out)


def flatten(prefix, obj, out):
    if isinstance(obj, dict):
        for k, v in obj.items():
            flatten(prefix + (k,), v, out)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        out.append((" / ".join(prefix), obj))
    elif isinstance(obj, (str, bool)) or obj is None:
        out.append((" / ".join(prefix), obj))


def render_budget(ctx):
    """The hook for `bodyshape eval budget`: its metrics.json's `rows` (population → row →
    vertex and measurement errors) as one table per population; any other metrics.json
    generically (headline, then every per-method number), so that a first run of a changed
    command still fills its markers. Pictures of the folder are copied as eval_budget_*.svg."""
    m = ctx.json("metrics.json")
    out = [eval_intro(ctx, m)]
    if m.get("protocol"):
        out += [wrap("Protocol: " + m["protocol"] + "."), ""]
    rows = m.get("rows")
    if isinstance(rows, dict) and rows:
        # bare and the three garments pooled ("dressed").
        shown = [p for p in ("bare", "dressed") if p in rows] or list(rows)
        for pop in shown:
            r = rows[pop]
            # The truth row is zero by construction (the protocol's check, not a result).
            names = [n for n in (m.get("row_names") or list(r)) if n in r and n != "truth"]
            trs = []
            for n in names:
                d = r[n]
                v = d.get("vertex_error_mm", {})
                me = d.get("measurement_error_mm", {})
                ma = d.get("measurement_abs_error_mm", {})
                trs.append([n, "%s / %s" % (f1(v.get("mean")), f1(v.get("p95")))] + [
                    "%s ± %s (%s)" % (f1(me.get(q, {}).get("mean"), 1, True),
                                      f1(me.get(q, {}).get("sd")),
                                      f1(ma.get(q, {}).get("mean")))
                    for q in ("height", "chest", "waist", "hip")])
            subjects = r[names[0]].get("subjects", "") if names else ""
            out += ["**%s** (%s subjects; error mean ± sd (mean |error|), mm)" % (pop, subjects),
                    "", table(["row", "vertex error, mean / 95 %", "height", "chest", "waist",
                               "hip"], trs), ""]
        # (each garment's rows are in budget.csv)
        parts = [q for q in BODY_PARTS
                 if all(q in rows.get(p, {}).get(n, {}).get("vertex_error_by_part_mm", {})
                        for p in shown for n in ("pipeline", "sscape pipeline"))]
        if parts:
            def part(pop, row, q):
                return rows[pop][row]["vertex_error_by_part_mm"][q].get("mean")
            trs = [[q.replace("_", " ")] + ["%s / %s" % (f1(part(p, "pipeline", q)),
                                                         f1(part(p, "sscape pipeline", q)))
                                            for p in shown] for q in parts]
            out += ["Vertex error per body part (to the true vertex, mean, mm; pipeline rows, "
                    "ours / S-SCAPE):", "",
                    table(["part"] + shown, trs), ""]
    else:
        flat = []
        flatten((), m.get("headline", {}), flat)
        if flat:
            out += [table(["headline", "value"], [[k, f1(v, 2) if isinstance(v, float) else v]
                                                  for k, v in flat]), ""]
        flat = []
        flatten((), m.get("per_method", {}), flat)
        flat = [x for x in flat if not x[0].endswith("count")][:80]
        if flat:
            out += [table(["per method", "value"], [[k, f1(v, 2) if isinstance(v, float) else v]
                                                    for k, v in flat]), ""]
    q = "_quick" if m.get("options", {}).get("quick") else ""
    for f in sorted(os.listdir(ctx.dir)):
        if f.endswith(".svg"):
            img = ctx.image(f, "eval_budget_%s%s.svg" % (f[:-4], q), f[:-4])
            if img:
                out.append(img)
    out.append("")
    return "\n".join(out)


# ----------------------------------------------------------------------------------------------
# bench fit (bench.json, bench.csv)


def render_bench(ctx):
    b = ctx.json("bench.json")
    acc = b.get("accuracy", {})
    s = b.get("sscape") or {}
    sa = s.get("accuracy", {})
    t = b.get("mean_seconds_per_frame", {})
    scan_v = []
    p = ctx.path("bench.csv")
    if os.path.exists(p):
        with open(p, newline="") as f:
            scan_v = [int(r["scan_vertices"]) for r in csv.DictReader(f)]

    def pair(a, k):
        return "%s mm (%s)" % (f1(a.get(k + "_error_mm")), f1(a.get(k + "_drift_mm")))

    n = b.get("frames", 0)

    def height(summary):
        mh = re.search(r"height " + NUM + " m", summary or "")
        return "%s m" % f1(num(mh.group(1)), 3) if mh else "–"

    truth = ""
    tp = ctx.path("sequence", "truth", "measurements.json")
    if os.path.exists(tp):
        truth = " (truth %s m)" % f1(read_json(tp).get("height"), 3)
    rows = [
        ["step-1 landmarks, %s (drift)" % ("frames 2–%d" % n if n > 2 else "frame 2"),
         pair(acc, "landmark"),
         pair(sa, "landmark") if sa else "–"],
        ["fitted body's landmarks (drift)", pair(acc, "fitted_landmark"),
         pair(sa, "fitted_landmark") if sa else "–"],
        ["body vertices to the true body (drift)", pair(acc, "body"),
         pair(sa, "body") if sa else "–"],
        ["height of the estimate" + truth, height(b.get("summary")),
         height(s.get("summary")) if s else "–"],
        ["landmarks / posture / shape / restriction (s per frame)", " / ".join(
            f1(t.get(k), 2) for k in ("landmarks", "posture", "shape", "restriction")),
         "tracking + joint fit"],
        ["**time per frame**", "**%s s**" % f1(t.get("total"), 2),
         "%s s" % f1(s.get("mean_seconds_per_frame"), 2) if s else "–"],
        ["training", "%s s" % f1(b.get("train_seconds"), 1),
         "%s s" % f1(s.get("train_seconds"), 2) if s else "–"],
        ["frames fitted", "%d of %d" % (n - b.get("failed", 0), n),
         "%d of %d" % (n - s.get("failed", 0), n) if s else "–"],
    ]
    out = [ctx.provenance(),
           "Template %s (%s vertices); %s of %d frames; scans of %s vertices." % (
               b.get("topology"), b.get("template_vertices"), b.get("motion", "squat"), n,
               span(scan_v, 0, "") if scan_v else "?"), "",
           table(["%s, %d frames" % (b.get("topology"), n), "ours", "S-SCAPE (same run)"], rows),
           ""]
    return "\n".join(out)


# ----------------------------------------------------------------------------------------------
# GoogleTest outputs ("[ measured ]" lines on stdout, --gtest_output=json)


def gtest_results(ctx):
    g = ctx.json("gtest.json")
    tests = []
    for suite in g.get("testsuites", []):
        for t in suite.get("testsuite", []):
            status = "passed"
            if t.get("status") == "NOTRUN" or t.get("result") == "SKIPPED":
                status = "skipped"
            elif t.get("failures"):
                status = "**failed**"
            tests.append((suite.get("name", "") + "." + t.get("name", ""), status,
                          t.get("time", "")))
    return tests


def measured_by_test(text):
    """The '[ measured ]' (and other printed) lines of each test, by test name."""
    cur, by = None, {}
    for line in text.splitlines():
        mt = re.match(r"\[ RUN      \] (\S+)", line)
        if mt:
            cur = mt.group(1)
            by[cur] = []
            continue
        if line.startswith("[       OK ]") or line.startswith("[  FAILED  ]"):
            cur = None
            continue
        if cur and line.strip() and not line.startswith("["):
            by[cur].append(line.strip())
        elif cur and line.startswith("[ measured ]"):
            by[cur].append(line[len("[ measured ]"):].strip())
    return by


NUM = r"([−+-]?\d+(?:\.\d+)?(?:e[−+-]?\d+)?)"


def num(s):
    return float(s.replace("−", "-"))


def tests_table(tests):
    """One sentence: how many of the tests passed, and which did not (with their times)."""
    bad = ["`%s` %s (%s)" % (t, s.strip("*"), tm) for t, s, tm in tests if "passed" not in s]
    total = sum(float(tm.rstrip("s") or 0) for _, _, tm in tests
                if re.fullmatch(r"[0-9.]+s", tm or ""))
    line = "%d of %d tests passed in %s s" % (len(tests) - len(bad), len(tests), f1(total, 0))
    return line + (": not passed " + ", ".join(bad) + "." if bad else ".")


def leftover(lines, used):
    """One line on what the tables leave out (the section's stdout-K.txt holds it)."""
    rest = [l for l in lines if l not in used]
    if not rest:
        return ""
    return "(%d further printed lines in the section's stdout.)\n" % len(rest)


def render_accuracy(ctx):
    tests = gtest_results(ctx)
    by = measured_by_test(ctx.stdout(0))
    out = [ctx.provenance(), tests_table(tests), ""]
    used = set()
    rows = []
    for name, lines in by.items():
        if not name.startswith("FitAccuracy.BareBody"):
            continue
        r = {"check": "full resolution" if "Full" in name else "proxy"}
        for l in lines:
            mm = re.search(r"(\d+) template vertices, (\d+) components; (\d+) scan vertices", l)
            if mm:
                r["size"] = "%s vertices, %s components" % (mm.group(1), mm.group(2))
                used.add(l)
            mm = re.search(r"posture only " + NUM + r" mm, T_0 \(after shape fitting\) " + NUM +
                           r" mm, body \(after the restriction\) " + NUM + r" mm; body to scan " +
                           NUM, l)
            if mm:
                r.update(posture=num(mm.group(1)), t0=num(mm.group(2)), body=num(mm.group(3)),
                         scan=num(mm.group(4)))
                used.add(l)
            mm = re.search(r"seconds: posture " + NUM + r", shape " + NUM + r", restriction " +
                           NUM, l)
            if mm:
                r["secs"] = "%s / %s / %s" % tuple(f1(num(mm.group(i)), 2) for i in (1, 2, 3))
                used.add(l)
        rows.append([r["check"], r.get("size", "?"), f1(r.get("posture"), 2), f1(r.get("t0"), 2),
                     "**%s**" % f1(r.get("body"), 2), f1(r.get("scan"), 2), r.get("secs", "–")])
    if rows:
        out += ["**Bare body, one frame, true landmarks** (subject seed 901, standard posture; mean "
                "distance of corresponding vertices to the true body, mm):", "",
                table(["model", "size", "posture only", "T_0", "body (≤ 10 mm)", "body to scan",
                       "posture / shape / restriction (s)"], rows), ""]
    dressed = []
    for name, lines in by.items():
        if name.startswith("FitAccuracy.Dressed"):
            dressed += lines
    if dressed:
        rows = {}
        for l in dressed:
            mm = re.match(r"(height|chest|waist): truth " + NUM + r" m, joint " + NUM +
                          r" m \(error " + NUM + r" mm\); single-scan errors (.*) mm; "
                          r"leave-one-out joint errors (.*) mm", l)
            if mm:
                q = mm.group(1)
                rows.setdefault(q, {}).update(
                    truth=num(mm.group(2)), err=num(mm.group(4)),
                    single=" / ".join(f1(num(x), 1, True) for x in mm.group(5).split()))
                used.add(l)
            mm = re.match(r"(height|chest|waist): single-scan sd " + NUM + r" mm, rms error " +
                          NUM + r" mm; leave-one-out joint sd " + NUM + r" mm", l)
            if mm:
                rows.setdefault(mm.group(1), {}).update(
                    sd=num(mm.group(2)), rms=num(mm.group(3)), sd4=num(mm.group(4)))
                used.add(l)
        if rows:
            out += ["**Dressed, 5 postures jointly** (subject seed 905 in a casual suit and shoes, "
                    "proxy model, true landmarks on every scan):", "",
                    table(["", "truth (m)", "5-scan joint error (mm)", "single-scan errors (mm)",
                           "single-scan sd / rms", "leave-one-out joint sd"],
                          [[q, f1(r.get("truth"), 4), "**%s**" % f1(r.get("err"), 1, True),
                            r.get("single", "–"), "%s / %s" % (f1(r.get("sd")), f1(r.get("rms"))),
                            f1(r.get("sd4"))] for q, r in rows.items()]), ""]
    for name, lines in by.items():
        if name.startswith("Pipeline.BareBodyInTheStandardPosture"):
            for l in lines:
                mm = re.match(r"height " + NUM + r" \(truth " + NUM + r"\)", l)
                if mm:
                    out += ["Bare subject in the standard posture (`%s`): standard-posture body "
                            "%s m tall against a true %s m." % (name, f1(num(mm.group(1)), 3),
                                                                f1(num(mm.group(2)), 3))]
                    used.add(l)
                mm = re.match(r"vertex error to the truth: posture only " + NUM +
                              r" mm, after all four steps " + NUM + r" mm; distance to scan " +
                              NUM, l)
                if mm:
                    out += ["Its vertex error to the truth: posture only %s mm, after all four "
                            "steps %s mm; distance to the scan %s mm." % tuple(
                                f1(num(mm.group(i)), 2) for i in (1, 2, 3))]
                    used.add(l)
                mm = re.match(r"frame 0 body height " + NUM, l)
                if mm:
                    out += ["Its frame body: %s m." % f1(num(mm.group(1)), 3), ""]
                    used.add(l)
    out.append(leftover([l for ls in by.values() for l in ls], used))
    return "\n".join(out)


def render_squat(ctx):
    tests = gtest_results(ctx)
    by = measured_by_test(ctx.stdout(0))
    pat = re.compile(r"squat, (.+?): predicted landmarks " + NUM + r" mm \(drift " + NUM +
                     r"\), fitted landmarks " + NUM + r" mm \(drift " + NUM +
                     r"\), body to the uncorrupted scan " + NUM + r" mm \(drift " + NUM +
                     r"\), body to the truth " + NUM + r" mm \(drift " + NUM + r"\)")
    res, used, per_frame = {}, set(), None
    for lines in by.values():
        for l in lines:
            mm = pat.match(l)
            if mm:
                res[mm.group(1)] = [num(mm.group(i)) for i in range(2, 10)]
                used.add(l)
            elif l.startswith("per frame, predicted / fitted landmarks (mm):"):
                if per_frame is None:
                    per_frame = l.split(":", 1)[1].strip()
                used.add(l)
    out = [ctx.provenance(), tests_table(tests), ""]
    if res:
        clean = res.get("clean")
        rows = []
        for cond, v in res.items():
            rel = ""
            if clean and cond != "clean":
                rel = "%s / %s" % tuple("%+.0f %%" % (100 * (v[i] / clean[i] - 1)) for i in (4, 6))
            rows.append([cond, "%s (%s)" % (f1(v[0]), f1(v[1])), "%s (%s)" % (f1(v[2]), f1(v[3])),
                         "%s (%s)" % (f1(v[4], 2), f1(v[5])), "%s (%s)" % (f1(v[6], 2), f1(v[7])),
                         rel.replace("-", "−")])
        out += ["Held-out bare subject (seed 907), 31-frame squat, 5 mm scans, landmarks on frame "
                "1 only, the 12-subject tracking model; means over frames (landmarks: frames "
                "2–31), mm, drift in brackets:", "",
                table(["condition", "predicted landmarks", "fitted landmarks",
                       "body to the clean scan", "body to the truth",
                       "rise over clean: to the scan / to the truth"], rows), ""]
    if per_frame:
        out += ["Per frame, clean, predicted / fitted landmarks (mm): " + per_frame, ""]
    out.append(leftover([l for ls in by.values() for l in ls], used))
    return "\n".join(out)


def render_measurements(ctx):
    tests = gtest_results(ctx)
    by = measured_by_test(ctx.stdout(0))
    out = [ctx.provenance(), tests_table(tests), ""]
    used = set()
    rows = []
    for name, lines in by.items():
        for l in lines:
            mm = re.match(r"subject (\d+) spread over 5 postures: height " + NUM + r" chest " +
                          NUM + r" waist " + NUM + r" hip " + NUM + r" mm", l)
            if mm:
                rows.append([name.split(".", 1)[1][:40], mm.group(1), " / ".join(
                    f1(num(mm.group(i))) for i in (2, 3, 4, 5))])
                used.add(l)
            elif re.match(r"subject \d+ ", l):
                used.add(l)  # per-posture lines: in the section's stdout
    if rows:
        out += ["Un-posing MakeHuman-posed bodies: spread of each measurement over 5 postures "
                "(standard, 2 CC0 poses, 2 random), mm (per-posture errors in the section's "
                "stdout):", "",
                table(["test", "subject", "height / chest / waist / hip"], rows), ""]
    out.append(leftover([l for ls in by.values() for l in ls], used))
    return "\n".join(out)


# ----------------------------------------------------------------------------------------------
# Component benchmarks (Google Benchmark JSON)

BENCH_NAMES = {
    "BM_ReadBaseObj": "read `base.obj` (OBJ reader, 19158 vertices)",
    "BM_PlyRoundTrip/0": "PLY write + read, binary",
    "BM_PlyRoundTrip/1": "PLY write + read, ASCII",
    "BM_LoadModel": "load the MakeHuman shape model (base + targets)",
    "BM_ShapeOneBody": "shape one body (macro + detail targets)",
    "BM_FitGarment": "fit one garment (`.mhclo`)",
    "BM_PoseFullBodyWithBvh": "pose a body with a BVH pose (163 bones)",
    "BM_PoseFullBodyWithPosture": "pose from a 17-bone posture through the MakeHuman rig",
    "BM_Skin17Bones": "17-bone linear blend skinning",
    "BM_TorsoPenetrationCount": "torso penetration test",
    "BM_Encode": "localised Laplace coordinates (encode)",
    "BM_HumanEnergyAndGradient": "E_human and its gradient",
    "BM_Project": "projection into a shape space",
    "BM_ScannerRayCast": "virtual scanner: ray casting",
    "BM_ScannerFusion": "virtual scanner: TSDF fusion + extraction",
    "BM_BoneHeatFullBody": "bone heat weights, full body",
    "BM_FullMarch": "fast marching, full mesh",
    "BM_TruncatedMarch20cm": "fast marching truncated at 20 cm",
    "BM_DiskDescriptors200": "200 geodesic disk descriptors (20 radii)",
    "BM_PostureToPoints": "posture fit to known correspondences",
    "BM_PostureNormalEquations": "posture normal equations",
    "BM_PostureToLandmarks": "E_lnd",
    "BM_PostureToScan": "E_nn (ICP)",
    "BM_NearestNeighbours": "nearest neighbours on a scan",
    "BM_SscapeTrain": "S-SCAPE training",
    "BM_SscapeFit": "S-SCAPE fit (frames jointly)",
}


def render_components(ctx):
    b = ctx.json("bench.json")
    ctxt = b.get("context", {})
    rows = []
    for r in b.get("benchmarks", []):
        if r.get("run_type") == "aggregate":
            continue
        unit = r.get("time_unit", "ns")
        name = r.get("name", "")
        base = name.split("/min_time")[0].split("/real_time")[0]
        desc = BENCH_NAMES.get(base) or BENCH_NAMES.get(base.split("/")[0]) or ""
        rows.append(["`%s`" % base, desc, "%s %s" % (f1(r.get("real_time"), 3), unit),
                     "%s %s" % (f1(r.get("cpu_time"), 3), unit), r.get("iterations", "")])
    out = [ctx.provenance(),
           "Google Benchmark: %s CPUs at %s MHz; load average at its start %s." % (
               ctxt.get("num_cpus", "?"), ctxt.get("mhz_per_cpu", "?"),
               ", ".join(f1(x, 2) for x in ctxt.get("load_avg", [])) or "?"), "",
           table(["benchmark", "what", "wall", "CPU (main thread)", "iterations"], rows), ""]
    return "\n".join(out)


# ----------------------------------------------------------------------------------------------
# Training (synth database + train), demo, test suite


def npz_meta(path):
    with zipfile.ZipFile(path) as z:
        return json.loads(z.read("meta.json"))


def render_training(ctx):
    cmds = ctx.rec.get("commands", [])
    rows_db, rows_tr = [], []
    for c in cmds:
        words = c.get("args") or c["command"].split()
        if "database" in words and "synth" in words:
            out_dir = words[words.index("--out") + 1]
            dbj = os.path.join(out_dir, "database.json")
            if not os.path.exists(dbj):
                continue
            db = read_json(dbj)
            topo = db.get("topology", {})
            rows_db.append([os.path.basename(out_dir), len(db.get("meshes", [])),
                            len(db.get("subjects", [])),
                            "%s / %s" % (topo.get("num_vertices"), topo.get("num_faces")),
                            hms(c.get("wall_seconds_time", c.get("wall_seconds"))),
                            "%d MiB" % round(c.get("peak_rss_mib", 0))])
        elif "train" in words:
            model = words[words.index("--out") + 1]
            if not os.path.exists(model):
                continue
            meta = npz_meta(model)
            tr = meta.get("training", {})
            stages = ", ".join("%s %s s" % (k, f1(v)) for k, v in tr.get("stage_seconds", {}).items())
            rows_tr.append([os.path.basename(model), "%s meshes" % tr.get("num_meshes"), stages,
                            hms(c.get("wall_seconds_time", c.get("wall_seconds"))),
                            "%s s" % f1(c.get("user_seconds"), 0),
                            "%d MiB" % round(c.get("peak_rss_mib", 0)),
                            "%s components, %s %%, %s MB" % (
                                meta.get("num_components"),
                                f1(100 * tr.get("explained_variance", 0)),
                                f1(os.path.getsize(model) / 1e6))])
    if not rows_db and not rows_tr:
        raise Missing("no database or model in %s" % ctx.dir)
    out = [ctx.provenance()]
    if rows_db:
        out += [table(["database", "meshes", "subjects", "vertices / faces per mesh", "wall",
                       "peak RSS"], rows_db), ""]
    if rows_tr:
        out += [table(["model", "database", "stages (wall)", "total wall", "CPU (user)",
                       "peak RSS", "model"], rows_tr), ""]
    return "\n".join(out)


def render_demo(ctx):
    text = ctx.stdout(0)
    mm = re.search(r"mean vertex error " + NUM + r" mm over (\d+) frames", text)
    if not mm:
        raise Missing("demo: no estimate line in its stdout")
    h = re.search(r"height " + NUM + r" m \(true " + NUM + r"\)\s+chest " + NUM + r" m \(true " +
                  NUM + r"\)\s+waist " + NUM + r" m \(true " + NUM + r"\)\s+hip " + NUM +
                  r" m \(true " + NUM + r"\)", text)
    per_frame = ""
    for c in ctx.rec.get("commands", []):
        words = c.get("args") or c["command"].split()
        if "--out" in words:
            rj = os.path.join(words[words.index("--out") + 1], "fit", "result.json")
            if os.path.exists(rj):
                r = read_json(rj)
                t = [f["seconds"]["total"] for f in r.get("frames", []) if "seconds" in f]
                if t:
                    per_frame = "%s s per frame" % f1(sum(t) / len(t), 2)
    out = [ctx.provenance(),
           "The 5-frame fit of a held-out dressed subject (the first frames of the squat): "
           "the bodies %s mm from the true bodies over %s frames%s." % (
               f1(num(mm.group(1))), mm.group(2), (", " + per_frame) if per_frame else "")]
    if h:
        v = [num(h.group(i)) for i in range(1, 9)]
        out.append("")
        out.append(table(["m", "height", "chest", "waist", "hip"],
                         [["estimate"] + [f1(v[i], 3) for i in (0, 2, 4, 6)],
                          ["truth"] + [f1(v[i], 3) for i in (1, 3, 5, 7)]]))
    targets = re.search(r"targets \(dressed, \|error\|\):\s*(.*)", text)
    if targets:
        out.append("")
        out.append("Its verdict: " + re.sub(r"\s{2,}", "; ", targets.group(1).strip()) + ".")
    out.append("")
    return "\n".join(out)


def render_tests(ctx):
    text = ctx.stdout(0)
    mm = re.search(r"(\d+)% tests passed, (\d+) tests failed out of (\d+)", text)
    if not mm:
        raise Missing("tests: no ctest summary")
    total = re.search(r"Total Test time \(real\) =\s*" + NUM + " sec", text)
    disabled = len(re.findall(r"\(Disabled\)", text))
    out = [ctx.provenance(),
           "%d tests, %s failed, %d disabled; `Total Test time` %s s." % (
               int(mm.group(3)), mm.group(2), disabled,
               f1(num(total.group(1)), 0) if total else "?")]
    junit = ctx.path("junit.xml")
    if os.path.exists(junit):
        cases = []
        for tc in ET.parse(junit).getroot().iter("testcase"):
            try:
                cases.append((float(tc.get("time", "0")), tc.get("name", "")))
            except ValueError:
                pass
        cases.sort(reverse=True)
        if cases:
            out.append("The slowest: " + "; ".join("`%s` %s s" % (n, f1(t, 0))
                                                  for t, n in cases[:5]) + ".")
    failed = re.findall(r"^\s*\d+ - (\S+) \(Failed\)", text, re.M)
    if failed:
        out.append("Failed: " + ", ".join("`%s`" % f for f in failed) + ".")
    out.append("")
    return "\n".join(out)


# ----------------------------------------------------------------------------------------------
# The registry and the document

SECTIONS = {
    "accuracy": ("Fitting accuracy checks", render_accuracy),
    "squat": ("Squat tracking and noise", render_squat),
    "e1": ("E1 minimal clothing", render_e1),
    "e2": ("E2 dressed static scans", render_e2),
    "e3": ("E3 noisy squat", render_e3),
    "e4": ("E4 dressed motion", render_e4),
    "coarse": ("Scans at a real capture's resolution", render_coarse),
    "bench-proxy": ("Speed: bench fit, proxy resolution", render_bench),
    "bench-full": ("Speed: bench fit, full resolution", render_bench),
    "components": ("Component benchmarks", render_components),
    "training": ("Training and database generation", render_training),
    "measurements": ("Measurements and un-posing", render_measurements),
    "demo": ("The demo", render_demo),
    "tests": ("Test suite", render_tests),
    "budget": ("Budget (hook for `bodyshape eval budget`)", render_budget),
}


def cmd_sections(_a):
    for name, (title, _) in SECTIONS.items():
        print("%-13s %s" % (name, title))
    print("\nCommands: see the section_* functions of scripts/results.sh "
          "(each section writes OUT/NAME/).")


MARK = re.compile(r"(<!-- results:([a-z0-9-]+) -->\n)(.*?)(<!-- /results:\2 -->)", re.S)


def cmd_render(a):
    out = os.path.abspath(a.out)
    doc = a.doc
    root = os.path.abspath(a.root or os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(doc, encoding="utf-8") as f:
        text = f.read()
    present = set(m.group(2) for m in MARK.finditer(text))
    main_doc = os.path.abspath(doc) == os.path.join(root, "docs", "RESULTS.md")
    only = set(a.only or [])
    done, kept = [], []

    def replace(m):
        name = m.group(2)
        if only and name not in only:
            return m.group(0)
        if name not in SECTIONS:
            kept.append((name, "no renderer"))
            return m.group(0)
        try:
            ctx = Ctx(out, name, doc, root)
            if ctx.rec.get("quick") and main_doc and not a.allow_quick:
                raise Missing("quick outputs are not rendered into docs/RESULTS.md "
                              "(--allow-quick)")
            body = wrap_long_lines(SECTIONS[name][1](ctx).rstrip("\n")) + "\n"
        except Missing as e:
            kept.append((name, str(e)))
            return m.group(0)
        except (KeyError, ValueError, TypeError, IndexError, json.JSONDecodeError,
                zipfile.BadZipFile, ET.ParseError) as e:
            kept.append((name, "cannot render (%s: %s)" % (type(e).__name__, e)))
            return m.group(0)
        done.append(name)
        return m.group(1) + body + m.group(4)

    new = MARK.sub(replace, text)
    for name in sorted(only - present):
        kept.append((name, "no <!-- results:%s --> markers in %s" % (name, doc)))
    if new != text:
        tmp = doc + ".tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(new)
        os.replace(tmp, doc)
    for n in done:
        print("results.py: rendered %s" % n, file=sys.stderr)
    for n, why in kept:
        print("results.py: kept the text of %s: %s" % (n, why), file=sys.stderr)
    print("results.py: %s: %d sections rendered, %d kept" % (doc, len(done), len(kept)),
          file=sys.stderr)
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sections")
    s.set_defaults(fn=cmd_sections)
    s = sub.add_parser("machine")
    s.add_argument("out")
    s.add_argument("--build", default="build")
    s.set_defaults(fn=cmd_machine)
    s = sub.add_parser("begin")
    s.add_argument("out")
    s.add_argument("name")
    s.add_argument("--quick", type=int, default=0)
    s.set_defaults(fn=cmd_begin)
    s = sub.add_parser("finish")
    s.add_argument("out")
    s.add_argument("name")
    s.add_argument("--status", type=int, default=0)
    s.set_defaults(fn=cmd_finish)
    s = sub.add_parser("render")
    s.add_argument("out")
    s.add_argument("--doc", default="docs/RESULTS.md")
    s.add_argument("--root")
    s.add_argument("--only", action="append")
    s.add_argument("--allow-quick", action="store_true")
    s.set_defaults(fn=cmd_render)
    a = p.parse_args()
    return a.fn(a) or 0


if __name__ == "__main__":
    sys.exit(main())
