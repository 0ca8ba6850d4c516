#!/bin/bash
# make_real.sh BUILD_DIR IN_DIR — real inputs for the contract sweep: six meshes of the CGAL data
# archive (Debian package libcgal-demo) as level sets 200 voxels across, each with the topology
# of its isosurface as NAME.expect (make_real.cpp), which check.py then asks of our meshes:
# ChineseDragon-10kv, armadillo and fandisk (genus 0), camel (genus 1) and elephant (genus 3),
# knot2 (two components of genus 1): the topology of the level set's isosurface at this
# resolution, which the particles must reproduce, whatever the source mesh's.
# (The archive's cheese, double-torus-3-holes and mech-holes-shark were left out: their level
# sets' isosurfaces have 2, 82 and 27 components, one of genus 132, or are not closed.)
set -euo pipefail
if [ $# -ne 2 ]; then echo "usage: $0 BUILD_DIR IN_DIR" >&2; exit 2; fi
BUILD=$(readlink -f "$1")
mkdir -p "$2"
"$BUILD/tools/contract_sweep/make_real" "$2" data/meshes/ChineseDragon-10kv.off data/meshes/armadillo.off \
    data/meshes/camel.off data/meshes/elephant.off data/meshes/fandisk.off data/meshes/knot2.off
