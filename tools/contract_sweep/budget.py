#!/usr/bin/env python3
"""budget.py OUT_DIR — one line per run of budget.sh: vertices, budget reached, rounds, restarts
from the seeds, smallest angle, share under 30 degrees, wall time, and the contract (check.py).
Exit status 0 when every run reached its budget and meets the contract."""
import glob
import json
import os
import sys

from check import contract, load


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = sys.argv[1]
    runs = []
    for rc in glob.glob(os.path.join(out, "*.rc")):
        name, target = os.path.basename(rc)[:-3].rsplit("_", 1)
        runs.append((name, int(target), rc[:-3]))
    ok = 0
    for name, target, base in sorted(runs):
        secs = open(base + ".time").read().split()[-1] if os.path.exists(base + ".time") else "?"
        if open(base + ".rc").read().strip() != "0":
            err = [l for l in open(base + ".err").read().splitlines() if l.strip()]
            print(f"{name:12} {target:>5} FAIL: {err[-1] if err else 'no stderr'}")
            continue
        rep, stats = load(base + ".rep.json"), load(base + ".stats.json")
        budget = stats["budget"]
        rounds = budget["rounds"]
        reasons = contract(name, rep)
        if not budget["reached"]:
            reasons.insert(0, "budget missed")
        ok += not reasons
        q = rep["quality"]
        print(f"{name:12} {target:>5} V {rep['vertices']:5} rounds {len(rounds):2} restarts "
              f"{sum(r['restarted'] for r in rounds)} min {q['min_angle_deg']:5.1f} <30 "
              f"{q['percent_under_30']:5.2f}% {secs:>6} s  "
              + ("PASS" if not reasons else "FAIL: " + "; ".join(reasons)))
    print(f"{len(runs)} runs, {ok} reach the budget and meet the contract")
    return 0 if ok == len(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
