#!/usr/bin/env bash
# starsim set-up on Debian 12. Installs what is missing, builds, and then
#   main : runs the main job, the micro-step reproduction of the seed's Table 1,
#          on the embedded default scenario (report in out/microstep/)
#   test : builds and runs the tests (Release, then an ASan+UBSan build), then
#          fuzzes the input readers for a bounded time (scripts/fuzz.sh)
#   build: only installs and builds
# Usage: bash scripts/dev.sh main|test|build
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(build-essential cmake pkg-config libeigen3-dev libopenimageio-dev
  openimageio-tools libopenexr-dev libtbb-dev catch2 libcfitsio-dev libtomlplusplus-dev
  libcli11-dev nlohmann-json3-dev librandom123-dev zlib1g-dev python3 python3-numpy python3-astropy python3-sep source-extractor
  clang libclang-rt-14-dev librsvg2-dev fonts-dejavu-core xplanet libnlopt-cxx-dev
  pybind11-dev python3-dev python3-pytest python3-matplotlib python3-pandas)

install_missing() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "starsim: installing ${missing[*]}"
    local sudo=""
    [[ $(id -u) == 0 ]] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y --no-install-recommends "${missing[@]}"
  fi
}

sudo_run() { if [[ $(id -u) == 0 ]]; then "$@"; else sudo "$@"; fi; }

JOBS=${JOBS:-$(nproc)}
build() {  # build DIR [cmake args...]
  local dir=$1; shift
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
  cmake --build "$dir" -j"$JOBS"
}

# Makes the build's Python module importable by Debian's /usr/bin/python3: a
# .pth file in the user's site-packages names build/python (as an editable
# install would). Run again from another checkout to point it there.
register_python() {
  [[ -d build/python/pystarsim ]] || return 0
  local site
  site=$(/usr/bin/python3 -m site --user-site)
  mkdir -p "$site"
  echo "$PWD/build/python" >"$site/pystarsim-build.pth"
  /usr/bin/python3 -c 'import pystarsim; print("starsim: pystarsim", pystarsim.__version__, "imports from", pystarsim.__path__[0])'
}

cmd=${1:-main}
install_missing
case "$cmd" in
  build) build build && register_python ;;
  main)
    build build -DSTARSIM_BUILD_TESTS=OFF -DSTARSIM_BUILD_BENCH=OFF
    register_python
    ./build/sim/cli/starsim microstep --out out/microstep
    ;;
  test)
    # The job-array test runs a private single-node Slurm: its packages, kept from starting services.
    for p in munge slurmctld slurmd slurm-client; do
      dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || { sudo_run bash scripts/slurm-local.sh install; break; }
    done
    # Tests and benchmarks on explicitly: `main` caches them OFF in the same build folder.
    build build -DSTARSIM_BUILD_TESTS=ON -DSTARSIM_BUILD_BENCH=ON
    ctest --test-dir build --output-on-failure --no-tests=error -j"$JOBS"
    # Sanitizer build of the tests (benchmarks off; -O1 -g1 keeps compile and run fast).
    cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DSTARSIM_SANITIZE=ON \
      -DSTARSIM_BUILD_TESTS=ON -DSTARSIM_BUILD_BENCH=OFF >/dev/null
    cmake --build build-asan -j"$JOBS"
    ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 LSAN_OPTIONS=suppressions="$PWD/tests/lsan.supp" \
      ctest --test-dir build-asan --output-on-failure --no-tests=error -j"$JOBS"
    # libFuzzer on the scenario loader and the CSV/JSON readers, 15 s per target.
    bash scripts/fuzz.sh 15
    ;;
  *) echo "usage: bash scripts/dev.sh main|test|build" >&2; exit 2 ;;
esac
