#!/usr/bin/env bash
# Installs, with apt, the Debian 12 packages the build and the tests need (as root), and only
# those that are missing. Nothing is downloaded from anywhere else.
set -euo pipefail

packages=(
  cmake make g++
  libopenvdb-dev libboost-iostreams-dev libtbb-dev libblosc-dev zlib1g-dev   # OpenVDB and its link deps
  libcli11-dev nlohmann-json3-dev                                            # the command line, --stats
  libgtest-dev libbenchmark-dev                                              # tests, benchmarks
  libpng-dev                                                                 # --preview pictures
  libopenvdb-tools                                                           # vdb_print, vdb_tool (peers)
  libcgal-demo libcgal-dev libeigen3-dev                                     # the real model (CGAL data: Stanford bunny); CGAL for vdb_iso_compare
  libvtk9-dev                                                                # vdb_iso_compare's flying edges + VTK decimation peer
  pybind11-dev python3-dev python3-numpy python3-pytest                      # the Python module and its tests
  python3-openvdb libboost-python-dev                                        # pyopenvdb grids, taken without a copy
  slurm-wlm munge                                                            # the farm's test: a private Slurm (tests/slurm)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
