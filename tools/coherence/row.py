#!/usr/bin/env python3
"""One row of measure.sh's table: a run's --log (iterations, seconds, self-checks) and its swim.

    row.py SEQUENCE MODE LOG.jsonl MESH_DIR MOTION.json
    row.py --header
    row.py --failed SEQUENCE MODE WHY

Frames: ok of logged; warm: frames started from the previous frame's particles (the log's
"warm_start"). Iterations and seconds are means per frame over the frames that were meshed and
over those after the first (the first frame of a coherent run is a cold start); b+d: births and
deaths of particles per frame after the first, and frames that stopped short of equilibrium,
from the frames' --stats in MESH_DIR when they are there.
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import swim  # noqa: E402

COLUMNS = "{:<12} {:<16} {:>6} {:>5} {:>10} {:>10} {:>9} {:>9} {:>8} {:>7}  {}"


def header():
    return COLUMNS.format("sequence", "mode", "frames", "warm", "iter/frame", "iter(2..)", "s/frame", "s(2..)",
                          "b+d(2..)", "swim", "self-check")


def read_log(path):
    records = []
    with open(path) as f:
        for line in f:
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                pass
    return sorted(records, key=lambda r: r["frame"])


def read_stats(mesh_dir, name, frame):
    """The particle counters of a frame's --stats (MESH_DIR/NAME.####.stats.json), or None."""
    try:
        with open(os.path.join(mesh_dir, f"{name}.{frame:04d}.stats.json")) as f:
            return json.load(f)["particles"]
    except (OSError, ValueError, KeyError):
        return None


def row(sequence, mode, log, mesh_dir, motion_path):
    records = read_log(log)
    done = [r for r in records if r.get("status") == "ok"]
    with open(motion_path) as f:
        motion = json.load(f)
    first = records[0]["frame"] if records else None     # a coherent run's cold start

    def mean(key, rs, digits):
        values = [r[key] for r in rs if r.get(key) is not None]
        return f"{np.mean(values):.{digits}f}" if values else "-"

    later = [r for r in done if r["frame"] != first]
    for r in done:
        stats = read_stats(mesh_dir, motion["name"], r["frame"])
        if stats:
            r["population"] = stats["births"] + stats["deaths"]
            r["stop_reason"] = stats["stop_reason"]
    unsettled = [str(r["frame"]) for r in done if r.get("stop_reason", "equilibrium") != "equilibrium"]
    checks = [r for r in records if r.get("status") != "skipped"]
    failed = [str(r["frame"]) for r in checks
              if r.get("status") != "ok" or not (r.get("self_check") or {}).get("ok")]
    verdict = "all ok" if checks and not failed else ("no frame" if not checks else
                                                      "failed: frames " + ",".join(failed))
    if unsettled:
        verdict += "; no equilibrium: frames " + ",".join(unsettled)
    swims = [s for _, s, _ in swim.sequence_swim(mesh_dir, motion, {r["frame"] for r in done}) if s is not None]
    warm = sum(1 for r in records if r.get("warm_start")) if any("warm_start" in r for r in records) else "-"
    return COLUMNS.format(sequence, mode, f"{len(done)}/{len(records)}", warm, mean("iterations", done, 1),
                          mean("iterations", later, 1), mean("seconds", done, 3), mean("seconds", later, 3),
                          mean("population", later, 1),
                          f"{np.mean(swims):.4f}" if swims else "-", verdict)


def main(argv):
    if argv[:1] == ["--header"]:
        print(header())
    elif argv[:1] == ["--failed"] and len(argv) == 4:
        print(COLUMNS.format(argv[1], argv[2], "-", "-", "-", "-", "-", "-", "-", "-", argv[3]))
    elif len(argv) == 5:
        print(row(*argv))
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
