#!/usr/bin/env bash
# Coverage-guided fuzzing of starsim's input readers with libFuzzer
# (tests/fuzz/README.md): scenario TOML, micro-step scenario TOML, CSV and
# compensation-model JSON.
#
# Usage: bash scripts/fuzz.sh [SECONDS_PER_TARGET] [BUILD_DIR]
#   SECONDS_PER_TARGET  fuzzing time of each target (default 15)
#   BUILD_DIR           build folder (default build-fuzz in the repository root)
# Environment:
#   FUZZ_TARGETS   space-separated subset of the targets (default: all eleven)
#   FUZZ_ARGS      extra libFuzzer flags, e.g. "-fork=2 -ignore_crashes=1"
#   FUZZ_CXX       C++ compiler (default: clang++, else clang++-14)
#   JOBS           build parallelism (default: nproc)
#
# For each target: replays every file in tests/fuzz/regressions/TARGET/ (each
# must run clean), then fuzzes a fresh copy of tests/fuzz/corpus/TARGET/ in
# BUILD_DIR/fuzz-work/TARGET/corpus for SECONDS_PER_TARGET seconds; findings
# (crash-*, timeout-*, leak-*, oom-*) go to BUILD_DIR/fuzz-work/TARGET/findings/,
# the log to BUILD_DIR/fuzz-work/TARGET/fuzz.log. Nothing is written under
# tests/. Exits non-zero if any replay or fuzzing run fails.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

SECONDS_PER_TARGET=${1:-15}
BUILD=${2:-build-fuzz}
[[ $SECONDS_PER_TARGET =~ ^[0-9]+$ ]] || { echo "usage: bash scripts/fuzz.sh [SECONDS_PER_TARGET] [BUILD_DIR]" >&2; exit 2; }
mkdir -p "$BUILD"
BUILD=$(cd "$BUILD" && pwd)
TARGETS=(${FUZZ_TARGETS:-fuzz_scenario fuzz_microstep_scenario fuzz_csv fuzz_json fuzz_bsc fuzz_catalogue_csv fuzz_frame
  fuzz_sweep fuzz_baseline fuzz_calibration fuzz_starmap_scenario})
JOBS=${JOBS:-$(nproc)}

if [[ -z ${FUZZ_CXX:-} ]]; then
  if command -v clang++ >/dev/null; then FUZZ_CXX=clang++
  elif command -v clang++-14 >/dev/null; then FUZZ_CXX=clang++-14
  else echo "fuzz: clang++ not found (Debian 12: apt-get install clang-14 libclang-rt-14-dev)" >&2; exit 2
  fi
fi

# ---- build ------------------------------------------------------------------
echo "fuzz: configuring and building in $BUILD ($FUZZ_CXX)"
cmake -S tests/fuzz -B "$BUILD" -DCMAKE_CXX_COMPILER="$FUZZ_CXX" >"$BUILD/configure.log" 2>&1 ||
  { cat "$BUILD/configure.log" >&2; echo "fuzz: configure failed" >&2; exit 2; }
cmake --build "$BUILD" -j"$JOBS" --target "${TARGETS[@]}" >"$BUILD/build.log" 2>&1 ||
  { tail -40 "$BUILD/build.log" >&2; echo "fuzz: build failed (full log: $BUILD/build.log)" >&2; exit 2; }

# ---- run --------------------------------------------------------------------
SYMBOLIZER=$(command -v llvm-symbolizer || command -v llvm-symbolizer-14 || true)
[[ -n $SYMBOLIZER ]] && export ASAN_SYMBOLIZER_PATH=$SYMBOLIZER
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:symbolize=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:symbolize=1}
# Third-party leaks starsim cannot free (tests/lsan.supp says which and why).
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$ROOT/tests/lsan.supp}
# Parser only or parser + use of the parsed scenario: see tests/fuzz/fuzz_scenario.cpp.
export STARSIM_FUZZ_PARSE_ONLY=${STARSIM_FUZZ_PARSE_ONLY:-0}

COMMON=(-timeout=5 -rss_limit_mb=2048 -malloc_limit_mb=2048)
read -r -a EXTRA <<<"${FUZZ_ARGS:-}"

dict_of() {
  case $1 in
    fuzz_scenario | fuzz_microstep_scenario | fuzz_sweep | fuzz_baseline | fuzz_calibration | fuzz_starmap_scenario)
      echo "$ROOT/tests/fuzz/toml.dict" ;;
    fuzz_csv | fuzz_catalogue_csv) echo "$ROOT/tests/fuzz/csv.dict" ;;
    fuzz_json) echo "$ROOT/tests/fuzz/json.dict" ;;
  esac
}

# Last value of "stat::NAME: value" / of "NAME: value" in a status line.
stat_of() { grep -o "^stat::$1: *[0-9]*" "$2" | tail -1 | grep -o '[0-9]*$' || true; }
status_of() { grep -E '^#[0-9]+' "$2" | grep -o "$1: [0-9]*" | tail -1 | grep -o '[0-9]*$' || true; }

failed=0
SUMMARY=()
for t in "${TARGETS[@]}"; do
  bin="$BUILD/$t"
  work="$BUILD/fuzz-work/$t"
  rm -rf "$work/corpus"
  mkdir -p "$work/corpus" "$work/findings"
  result=ok

  # Regression inputs: each must run clean.
  reg="$ROOT/tests/fuzz/regressions/$t"
  nreg=0
  if [[ -d $reg ]]; then
    mapfile -t files < <(find "$reg" -type f ! -name '*.md' ! -name '.*' | sort)
    nreg=${#files[@]}
    if ((nreg)); then
      echo "fuzz: $t: replaying $nreg regression input(s) from tests/fuzz/regressions/$t"
      : >"$work/regressions.log"
      bad=()
      for f in "${files[@]}"; do  # one process per input, so every failing input is named
        if ! "$bin" "${COMMON[@]}" -runs=1 "$f" >>"$work/regressions.log" 2>&1; then
          bad+=("$(basename "$f")")
          echo "fuzz: $t: regression input FAILS: $f" >&2
        fi
      done
      if ((${#bad[@]})); then
        result="${#bad[@]}/$nreg REGRESSION INPUT(S) FAIL: ${bad[*]} (log: $work/regressions.log)"
        failed=1
      fi
    fi
  fi

  # Fuzzing on a copy of the seed corpus.
  seeds="$ROOT/tests/fuzz/corpus/$t"
  [[ -d $seeds ]] && cp -R "$seeds/." "$work/corpus/"
  nseed=$(find "$work/corpus" -type f | wc -l)
  dict=$(dict_of "$t")
  log="$work/fuzz.log"
  echo "fuzz: $t: fuzzing ${SECONDS_PER_TARGET} s from $nseed seed(s) (log: $log)"
  rc=0
  (cd "$work" && "$bin" "${COMMON[@]}" -max_total_time="$SECONDS_PER_TARGET" -print_final_stats=1 \
      ${dict:+-dict="$dict"} -artifact_prefix="$work/findings/" "${EXTRA[@]}" "$work/corpus") >"$log" 2>&1 || rc=$?
  runs=$(stat_of number_of_executed_units "$log")
  eps=$(stat_of average_exec_per_sec "$log")
  rss=$(stat_of peak_rss_mb "$log")
  cov=$(status_of cov "$log")
  ft=$(status_of ft "$log")
  ncorp=$(find "$work/corpus" -type f | wc -l)
  if ((rc != 0)); then
    failed=1
    kinds=$(cd "$work/findings" && ls 2>/dev/null | sed 's/-.*//' | sort | uniq -c | awk '{printf "%s%s x%s", sep, $2, $1; sep=", "}')
    reason=$(grep -m1 -E '^==[0-9]+==ERROR|runtime error:|terminate called|PROPERTY VIOLATED|ALARM|out-of-memory|Timeout' "$log" || true)
    [[ $result == ok ]] && result="" || result="$result; "
    result+="FINDING exit $rc: ${kinds:-no artifact} -- ${reason:0:160}"
  fi
  SUMMARY+=("$(printf 'fuzz: %-24s %4ss runs %-9s exec/s %-6s cov %-5s ft %-6s corpus %s->%s rss %sMB regressions %s  result: %s' \
    "$t" "$SECONDS_PER_TARGET" "${runs:-?}" "${eps:-?}" "${cov:-?}" "${ft:-?}" "$nseed" "$ncorp" "${rss:-?}" "$nreg" "$result")")
done

echo
echo "fuzz: summary (findings in $BUILD/fuzz-work/TARGET/findings/)"
printf '%s\n' "${SUMMARY[@]}"
exit $failed
