#!/usr/bin/env python3
"""Makes a synthetic drilling log from a series the engine wrote (standard library only).

    stickslip simulate TRUTH.json --out series.csv
    scripts/synthetic-log.py series.csv LOG.csv --every 20 --columns surface_torque_nm \
        --noise surface_torque_nm=50 --seed 1

keeps t_s and the named columns of every EVERY-th row, and adds Gaussian noise of the
given standard deviations (from Python's Mersenne Twister, seeded).
"""
import argparse
import csv
import random


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("series")
    p.add_argument("log")
    p.add_argument("--every", type=int, default=20)
    p.add_argument("--columns", nargs="+", required=True)
    p.add_argument("--noise", nargs="*", default=[], help="COLUMN=SD")
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    noise = {k: float(v) for k, v in (n.split("=") for n in a.noise)}
    rng = random.Random(a.seed)
    with open(a.series) as f, open(a.log, "w", newline="") as out:
        rows = csv.DictReader(f)
        w = csv.writer(out)
        w.writerow(["t_s"] + a.columns)
        for i, row in enumerate(rows):
            if i % a.every:
                continue
            values = [float(row[c]) + (rng.gauss(0.0, noise[c]) if c in noise else 0.0) for c in a.columns]
            w.writerow([row["t_s"]] + [repr(v) for v in values])


if __name__ == "__main__":
    main()
