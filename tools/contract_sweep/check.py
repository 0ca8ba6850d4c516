#!/usr/bin/env python3
"""check.py OUTDIR — check every run of a sweep.sh output directory against the mesh contract.

Per run NAME_sS_tT (files .rc .err .ply .stats.json .rep.json written by sweep.sh):
  - exit code 0 (else FAIL with the last stderr line), report present;
  - components / genus as expected for the input (EXPECT below);
  - closed: no boundary edges, every component closed (hyperboloid: 2 open sheets, each genus 0
    with exactly one boundary loop);
  - 0 non-manifold edges and vertices, 0 misoriented edges, 0 degenerate and 0 duplicate
    triangles, 0 intersecting pairs (must have been computed);
  - at most 2% of triangles with min angle under 30 deg, none under 20 (min angle >= 20);
  - the .ply of every thread count of the same input and scale byte-identical (cmp).
Prints one line per run and a summary. Exit status 0 when every run meets the contract, else 1.
"""
import filecmp
import glob
import json
import os
import re
import sys
from collections import defaultdict

# input name -> (components, sorted list of genera), or "hyperboloid"
EXPECT_DIR = None   # the sweep's input directory (sweep.info): NAME.expect files there win


def expect(name):
    if EXPECT_DIR:
        path = os.path.join(EXPECT_DIR, name + ".expect")
        if os.path.exists(path):   # make_real.cpp: "components genus genus ..."
            n, *genera = (int(x) for x in open(path).read().split())
            return (n, sorted(genera))
    if name.startswith("pair_"):
        return (2, [0, 0])
    if name in ("torus", "thintorus"):
        return (1, [1])
    if name == "genus2":
        return (1, [2])
    if name.startswith("neck") or name.startswith("plat") or name in ("sphere", "model", "model_small"):
        return (1, [0])
    if name == "hydrogen":
        return (3, [0, 0, 1])
    if name == "hyperboloid":
        return "open2"
    return None


def contract(name, rep):
    """The contract's failures of one report (a list of reasons; empty: met)."""
    reasons = []
    q = rep["quality"]
    topo = rep["topology"]
    minang = q["min_angle_deg"]
    p30 = q["percent_under_30"]
    comps = topo["component_list"]
    genera = sorted(c["genus"] for c in comps)
    exp = expect(name)
    if exp is None:
        reasons.append("no expectation for this input")
    elif exp == "open2":
        if topo["components"] != 2:
            reasons.append(f"components {topo['components']} (want 2)")
        for i, c in enumerate(comps):
            if c["closed"] or c["boundary_loops"] != 1 or c["genus"] != 0:
                reasons.append(f"sheet {i}: closed={c['closed']} loops={c['boundary_loops']} genus={c['genus']} (want open, 1 loop, genus 0)")
    else:
        nc, ng = exp
        if topo["components"] != nc:
            reasons.append(f"components {topo['components']} (want {nc})")
        if genera != ng:
            reasons.append(f"genus {genera} (want {ng})")
        if topo["boundary_edges"] != 0:
            reasons.append(f"boundary_edges {topo['boundary_edges']}")
        elif topo["closed_components"] != topo["components"]:
            reasons.append(f"open components {topo['components'] - topo['closed_components']}")
    for k in ("non_manifold_edges", "non_manifold_vertices", "misoriented_edges",
              "degenerate_triangles", "duplicate_triangles"):
        if topo[k] != 0:
            reasons.append(f"{k} {topo[k]}")
    if topo["intersecting_pairs"] is None:
        reasons.append("intersections not computed")
    elif topo["intersecting_pairs"] != 0:
        reasons.append(f"intersecting_pairs {topo['intersecting_pairs']}"
                       + ("+" if topo.get("intersections_capped") else ""))
    if minang is None or minang < 20.0:
        reasons.append(f"min angle {minang} < 20")
    if p30 is None or p30 > 2.0:
        reasons.append(f"{p30}% under 30 > 2%")
    return reasons


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = sys.argv[1]
    global EXPECT_DIR
    info = os.path.join(out, "sweep.info")
    if os.path.exists(info):
        for line in open(info):
            if line.startswith("in "):
                EXPECT_DIR = line[3:].strip()
    runs = []
    for rc_file in sorted(glob.glob(os.path.join(out, "*.rc"))):
        base = rc_file[:-3]
        m = re.match(r"(.+)_s([^_]+)_t(\d+)$", os.path.basename(base))
        if not m:
            continue
        runs.append((m.group(1), m.group(2), int(m.group(3)), base))
    runs.sort(key=lambda r: (r[0], float(r[1]), r[2]))

    # determinism: group the meshes of one input and scale over thread counts
    groups = defaultdict(list)
    for name, s, t, base in runs:
        groups[(name, s)].append(base)
    same = {}
    for key, bases in groups.items():
        plys = [b + ".ply" for b in bases]
        if len(plys) < 2 or not all(os.path.exists(p) for p in plys):
            same[key] = None
        else:
            same[key] = all(filecmp.cmp(plys[0], p, shallow=False) for p in plys[1:])

    n_runs = len(runs)
    n_mesh = n_pass = 0
    hdr = f"{'input':<16} {'scale':>5} {'t':>2} {'V':>7} {'iters':>6} {'minang':>6} {'%<30':>6} {'sec':>6}  result"
    print(hdr)
    print("-" * len(hdr))
    for name, s, t, base in runs:
        reasons = []
        notes = []
        rc = open(base + ".rc").read().strip()
        rep = load(base + ".rep.json") if rc == "0" else None
        stats = (load(base + ".stats.json") or {}) if rc == "0" else {}
        secs = open(base + ".time").read().strip() if os.path.exists(base + ".time") else "?"
        V = iters = minang = p30 = "-"
        if rc != "0":
            err = [l for l in open(base + ".err").read().splitlines() if l.strip()] if os.path.exists(base + ".err") else []
            reasons.append(f"exit {rc}: {err[-1] if err else '(no stderr)'}")
        elif rep is None:
            reasons.append("no report")
        if rc == "0" and os.path.exists(base + ".ply"):
            n_mesh += 1
        if stats:
            iters = stats.get("particles", {}).get("iterations", "-")
        if rep is not None:
            V = rep["vertices"]
            q = rep["quality"]
            topo = rep["topology"]
            minang = q["min_angle_deg"]
            p30 = q["percent_under_30"]
            reasons += contract(name, rep)
            comps = topo["component_list"]
            # not part of the contract: reported as notes only
            bad_or = [c["orientation"] for c in comps if c["orientation"] != "outward"]
            if bad_or:
                notes.append(f"orientation {','.join(sorted(set(bad_or)))} x{len(bad_or)}")
            if topo.get("unreferenced_vertices"):
                notes.append(f"unreferenced_vertices {topo['unreferenced_vertices']}")
        sm = same.get((name, s))
        if sm is False:
            reasons.append("ply differs between thread counts")
        elif sm is None:
            reasons.append("no t1/t2 pair to compare")
        ok = not reasons
        n_pass += ok
        fmt = lambda x, f: (f % x) if isinstance(x, (int, float)) else str(x)
        line = (f"{name:<16} {s:>5} {t:>2} {fmt(V, '%d'):>7} {fmt(iters, '%d'):>6} "
                f"{fmt(minang, '%.2f'):>6} {fmt(p30, '%.2f'):>6} {secs:>6}  "
                + ("PASS" if ok else "FAIL: " + "; ".join(reasons)))
        if notes:
            line += "  [note: " + "; ".join(notes) + "]"
        print(line)
    n_pairs = sum(1 for v in same.values() if v is not None)
    n_same = sum(1 for v in same.values() if v)
    print(f"{n_runs} runs, {n_mesh} meshes, {n_pass} meet the full contract, "
          f"t1==t2 on {n_same} of {n_pairs} input/scale pairs ({len(same)} input/scale groups)")
    info = os.path.join(out, "sweep.info")
    if os.path.exists(info):
        for l in open(info):
            if l.startswith("wall_seconds"):
                print("sweep " + l.strip())
    return 0 if n_pass == n_runs else 1


if __name__ == "__main__":
    sys.exit(main())
