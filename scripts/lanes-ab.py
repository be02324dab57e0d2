#!/usr/bin/env python3
"""Issue 27's whole-process ratios, interleaved: the studies of the criterion group
`lanes` (crates/cli/benches/command.rs: the 64-sample study of
crates/study/benches/study-64.json and its variants), each run as a whole process on
one thread with the default lanes, with one lane (STICKSLIP_LANES=1), and through a
reference binary with one lane, one after the other N times. It prints the least and
the median time of each, and their ratios. On a busy virtual machine the least of many
interleaved runs is steadier than criterion's intervals of ten: every run of a fixed
workload is its own time plus whatever the host took.

Usage: python3 scripts/lanes-ab.py NEW REFERENCE [--runs N] [--only NAME]
NEW and REFERENCE are stickslip binaries (the reference: the engine before issue 27,
commit 514bd25, with the STICKSLIP_LANES knob). Python 3, standard library only.
"""
import argparse, copy, json, os, statistics, subprocess, tempfile, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def studies():
    base = json.load(open(os.path.join(ROOT, "crates/study/benches/study-64.json")))
    out = {"threshold_64_at_20": base}
    s = copy.deepcopy(base)
    s["simulation"] = {"duration_s": 30, "dt_s": 0.001, "skip_s": 10, "elements": 200}
    s["grid"]["table.speed_rpm"] = [40, 80, 120, 160]
    s["random"]["samples"] = 4
    out["threshold_16_at_200"] = s
    s = copy.deepcopy(base)
    s["simulation"]["duration_s"] = 120
    s["grid"]["table.speed_rpm"] = [75]
    del s["random"]
    out["threshold_1_at_20"] = s
    s = copy.deepcopy(base)
    s["model"] = {"bit": {"law": "rgd"}, "wob": {"amplitude_n": 0}}
    out["rgd_64_at_20"] = s
    s = copy.deepcopy(base)
    s["model"] = {"top_drive": {"mode": "pi"}}
    out["pi_64_at_20"] = s
    s = copy.deepcopy(base)
    s["model"] = {"bit": {"law": "stribeck"}}
    out["stribeck_64_at_20"] = s
    return out


def timed(binary, study, out, lanes):
    env = dict(os.environ)
    env.pop("STICKSLIP_LANES", None)
    if lanes:
        env["STICKSLIP_LANES"] = lanes
    start = time.perf_counter()
    subprocess.run([binary, "run", study, "--out", out, "--threads", "1", "--no-plot", "--force", "--quiet"],
                   env=env, check=True)
    return time.perf_counter() - start


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("new")
    ap.add_argument("reference")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--only")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="stickslip-lanes-ab-")
    print(f"{'study':22} {'default':>16} {'one lane':>16} {'reference':>16}  default/ref  one lane/default")
    for name, study in studies().items():
        if a.only and a.only != name:
            continue
        path = os.path.join(work, f"{name}.json")
        json.dump(study, open(path, "w"))
        out = os.path.join(work, name)
        runs = {"default": [], "one": [], "ref": []}
        # More runs of the short study, whose time the host's noise moves the most.
        for _ in range(a.runs * (3 if name == "threshold_1_at_20" else 1)):
            runs["default"].append(timed(a.new, path, out, None))
            runs["one"].append(timed(a.new, path, out, "1"))
            runs["ref"].append(timed(a.reference, path, out, "1"))
        least = {k: min(v) for k, v in runs.items()}
        median = {k: statistics.median(v) for k, v in runs.items()}
        cell = lambda k: f"{1e3 * least[k]:7.1f} ({1e3 * median[k]:6.1f})"
        print(f"{name:22} {cell('default')} {cell('one')} {cell('ref')}  "
              f"{least['default'] / least['ref']:.3f} ({median['default'] / median['ref']:.3f})  "
              f"{least['one'] / least['default']:.2f} ({median['one'] / median['default']:.2f})",
              flush=True)
    print("ms: least (median) of the runs; ratios of the least (of the medians)")


if __name__ == "__main__":
    main()
