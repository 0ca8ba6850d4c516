#!/bin/bash
# make_inputs.sh BUILD_DIR IN_DIR — the 27 inputs of the contract sweep, into IN_DIR:
#   the bundled samples hyperboloid, hydrogen, sphere, torus and model_small, plus model (the
#   200-voxel bunny, for budget.sh only) in IN_DIR/samples; four two-spheres pairs (radius 8 and
#   12, gaps 0.3 and 0.6 voxel) as level sets and as fogs; OpenVDB's five platonic solids
#   (vdb_tool); genus2(), thinNeck(1.5) and torus(20, 3) from vpi::samples, and binary and
#   smoothed masks, a label volume, a Bool grid and a class-less level set (make_extra.cpp).
# BUILD_DIR is a configured and built tree of this project (Release).
set -euo pipefail
if [ $# -ne 2 ]; then echo "usage: $0 BUILD_DIR IN_DIR" >&2; exit 2; fi
BUILD=$(readlink -f "$1")
IN=$2
mkdir -p "$IN/samples"
IN=$(readlink -f "$IN")

"$BUILD/tools/vdb_particle_iso_samples" "$IN/samples" >/dev/null
for f in hyperboloid hydrogen sphere torus model_small; do cp -f "$IN/samples/$f.vdb" "$IN/$f.vdb"; done

for R in 8 12; do
  for g in 0.3 0.6; do
    c=$(python3 -c "print($R + $g / 2)")
    tag="pair_r${R}_g${g#0.}"   # pair_r8_g3: radius 8, gap 0.3
    spheres=(-sphere voxel=1 radius=$R center="(-$c,0,0)" -sphere voxel=1 radius=$R center="($c,0,0)" -union)
    vdb_tool "${spheres[@]}" -write "$IN/$tag.vdb" >/dev/null
    vdb_tool "${spheres[@]}" -ls2fog -write "$IN/${tag}_fog.vdb" >/dev/null
  done
done

for F in 4 6 8 12 20; do
  vdb_tool -platonic faces=$F scale=30 voxel=1 -write "$IN/plat$F.vdb" >/dev/null
done

"$BUILD/tools/contract_sweep/make_extra" "$IN" 2>/dev/null
echo "$(ls "$IN"/*.vdb | wc -l) inputs in $IN"
