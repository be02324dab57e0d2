#!/usr/bin/env python3
"""The boundary finder against dense grids: the evidence behind the table in
docs/study.md (the boundary finder, "What it cannot see, and says"; issue 24).

Usage: python3 scripts/boundary-vs-grid.py BIN [--work DIR] [--probes N] [--reuse-grids DIR]

BIN is a stickslip binary (e.g. target/release/stickslip). Ten studies of one shape:
Stribeck law seeds 1 to 6 and threshold law seeds 3 to 6; static WOB 40 kN, WOB
amplitude 0, 5 and 10 kN (the grid), 3 random draws of bit.friction (0.4 to 0.6) and
bit.static_torque_nm (4000 to 7000); 8 elements, 20 s with the first 8 s skipped. Each is
run twice: as a boundary study along table.speed_rpm (30 to 150, scan 13, tolerance
0.25, `probes` N if given, else the engine's default) and as a dense grid of the same
speeds every 0.25 rpm (481 speeds, 4329 runs a study), with
`BIN run --threads 1 --no-plot --quiet --force`, then `BIN export` for the CSVs.
The study files go to WORK/studies/, the outputs to WORK/out/{b,g}-LAW-SEED/.

It checks that every replicate r has the same parameter values in both studies and that
boundary runs at speeds of the dense grid have identical metrics; then classifies every
regime change between neighbouring runs of the dense grid as found (a bracket of
boundary.csv overlaps it), flagged (it lies in a `suspected` stretch of
boundary_summary.csv) or neither, and prints the counts per study and in total, the
boundary runs as a fraction of the grids', the number and total rpm of suspected
stretches, and every change neither found nor flagged with the dense runs around it.

The grids are 43290 runs (a few minutes on one core; the boundary studies about 30 s);
--reuse-grids DIR reads the g-* outputs (with csv/) of an earlier WORK/out instead, to
measure a change to the finder without running them again.
Python 3, standard library only.
"""
import argparse, csv, json, os, re, subprocess, sys

STUDIES = [("stribeck", s) for s in range(1, 7)] + [("threshold", s) for s in range(3, 7)]
WOBS = [0.0, 5000.0, 10000.0]
REPS = 3
FROM, TO, SCAN, TOL, STEP = 30.0, 150.0, 13, 0.25, 0.25
RANDOM = {
    "bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6},
    "bit.static_torque_nm": {"dist": "uniform", "min": 4000, "max": 7000},
}
GRID_RUNS = (round((TO - FROM) / STEP) + 1) * len(WOBS) * REPS
STRETCH = re.compile(r"replicate (\d+): ([\d.]+) to ([\d.]+) \(([^)]*)\)")
NOT_METRICS = {"sample", "grid_point", "stage", "wall_time_s"}


def study(law, seed, kind, probes):
    """The study file: kind "b" (boundary) or "g" (dense grid)."""
    s = {
        "name": f"{kind}-{law}-{seed}",
        "model": {"bit": {"law": law}, "wob": {"static_n": 40000, "amplitude_n": 5000}},
        "simulation": {"duration_s": 20, "dt_s": 0.001, "skip_s": 8, "elements": 8},
        "grid": {"wob.amplitude_n": [0, 5000, 10000]},
        "random": {"samples": REPS, "seed": seed, "parameters": RANDOM},
    }
    if kind == "b":
        s["boundary"] = {"axis": "table.speed_rpm", "from": FROM, "to": TO, "scan": SCAN, "tolerance": TOL}
        if probes is not None:
            s["boundary"]["probes"] = probes
    else:
        s["grid"]["table.speed_rpm"] = {"from": FROM, "to": TO, "step": STEP}
    return s


def sh(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stdout}\n{r.stderr}")


def run_all(binary, work, probes, reuse):
    os.makedirs(f"{work}/studies", exist_ok=True)
    for law, seed in STUDIES:
        for kind in ("b", "g"):
            s = study(law, seed, kind, probes)
            path = f"{work}/studies/{s['name']}.json"
            with open(path, "w") as f:
                json.dump(s, f, indent=1)
            if kind == "g" and reuse:
                continue
            out = f"{work}/out/{s['name']}"
            sh([binary, "run", path, "--out", out, "--threads", "1", "--no-plot", "--quiet", "--force"])
            sh([binary, "export", out])
            print(f"ran {s['name']}", file=sys.stderr)


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def lines(runs):
    """Runs by line (WOB amplitude, replicate), in order of speed; failed runs as "failed"."""
    out = {}
    for r in runs:
        if r["status"] != "ok":
            r["regime"] = "failed"
        out.setdefault((float(r["wob.amplitude_n"]), int(r["replicate"])), []).append(r)
    for v in out.values():
        v.sort(key=lambda r: float(r["table.speed_rpm"]))
    return out


def analyse(work, grids):
    rows, problems, neither = [], [], []
    n_runs = {"b": 0, "g": 0}
    susp_n, susp_rpm, failed = 0, 0.0, 0
    for law, seed in STUDIES:
        name = f"{law}-{seed}"
        bdir, gdir = f"{work}/out/b-{name}/csv", f"{grids}/g-{name}/csv"
        brun, grun = read(f"{bdir}/runs.csv"), read(f"{gdir}/runs.csv")
        n_runs["b"] += len(brun)
        n_runs["g"] += len(grun)
        if len(grun) != GRID_RUNS:
            problems.append(f"{name}: {len(grun)} grid runs, not {GRID_RUNS}")
        failed += sum(r["status"] != "ok" for r in brun + grun)
        values = {}
        for r in brun + grun:
            values.setdefault(int(r["replicate"]), set()).add(tuple(r[p] for p in RANDOM))
        problems += [f"{name}: replicate {k} has parameter values {v}" for k, v in values.items() if len(v) != 1]
        bl, gl = lines(brun), lines(grun)
        for key, runs in bl.items():
            dense = {float(r["table.speed_rpm"]): r for r in gl[key]}
            for r in runs:
                g = dense.get(float(r["table.speed_rpm"]))
                if g is not None and any(r[c] != g[c] for c in g if c in r and c not in NOT_METRICS):
                    problems.append(f"{name} {key}: metrics differ at {r['table.speed_rpm']} rpm")
        brackets, stretches = {}, {}
        for row in read(f"{bdir}/boundary.csv"):
            key = (float(row["wob.amplitude_n"]), int(row["replicate"]))
            brackets.setdefault(key, []).append((float(row["lower_rpm"]), float(row["upper_rpm"])))
        for row in read(f"{bdir}/boundary_summary.csv"):
            for m in STRETCH.finditer(row["suspected"] or ""):
                key = (float(row["wob.amplitude_n"]), int(m.group(1)))
                lo, hi = float(m.group(2)), float(m.group(3))
                stretches.setdefault(key, []).append((lo, hi, m.group(4)))
                susp_n += 1
                susp_rpm += hi - lo
        row = {"study": name, "b_runs": len(brun), "g_runs": len(grun),
               "changes": 0, "found": 0, "flagged": 0, "neither": 0}
        for key, runs in sorted(gl.items()):
            for p, q in zip(runs, runs[1:]):
                if p["regime"] == q["regime"]:
                    continue
                a, b = float(p["table.speed_rpm"]), float(q["table.speed_rpm"])
                # Found: a bracket overlaps the change by a positive length (a bracket
                # that only touches it at an end brackets another change).
                if any(lo < b and hi > a for lo, hi in brackets.get(key, [])):
                    cls = "found"
                elif any(lo < b and hi > a for lo, hi, _ in stretches.get(key, [])):
                    cls = "flagged"
                else:
                    cls = "neither"
                    near = [r for r in runs if a - 1 - 1e-9 <= float(r["table.speed_rpm"]) <= b + 1 + 1e-9]
                    neither.append((name, key, p["regime"], q["regime"], a, b, near))
                row["changes"] += 1
                row[cls] += 1
        rows.append(row)

    cols = ["b_runs", "g_runs", "changes", "found", "flagged", "neither"]
    total = {"study": "total", **{c: sum(r[c] for r in rows) for c in cols}}
    print(f"{'study':14}" + "".join(f"{c:>9}" for c in cols))
    for r in rows + [total]:
        print(f"{r['study']:14}" + "".join(f"{r[c]:9}" for c in cols))
    print(f"boundary runs: {n_runs['b']} of the grids' {n_runs['g']} ({100 * n_runs['b'] / n_runs['g']:.1f}%)")
    print(f"suspected stretches: {susp_n}, {susp_rpm:.2f} rpm in all")
    for name, (w, rep), fr, to, a, b, near in neither:
        print(f"\nneither: {name} wob.amplitude_n={w:g} replicate {rep}: {fr} -> {to} between {a:g} and {b:g} rpm")
        for r in near:
            print(f"  {float(r['table.speed_rpm']):7.2f} rpm  {r['regime']:11} "
                  f"stick_slip_cycles={r['stick_slip_cycles']:>2}  stick_fraction={float(r['stick_fraction'] or 'nan'):.3f}")
    if problems:
        print("\nchecks FAILED:\n  " + "\n  ".join(problems))
        sys.exit(1)
    print(f"\nchecks passed: parameter values per replicate agree, shared runs identical; {failed} failed runs")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("binary", metavar="BIN", help="a stickslip binary")
    ap.add_argument("--work", metavar="DIR", default="boundary-vs-grid", help="work directory (default: %(default)s)")
    ap.add_argument("--probes", metavar="N", type=int, default=None, help="boundary.probes (default: the engine's)")
    ap.add_argument("--reuse-grids", metavar="DIR", help="read the dense grids' g-* outputs from DIR")
    a = ap.parse_args()
    run_all(os.path.abspath(a.binary), a.work, a.probes, a.reuse_grids)
    analyse(a.work, a.reuse_grids or f"{a.work}/out")


if __name__ == "__main__":
    main()
