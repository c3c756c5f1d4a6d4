#!/usr/bin/env bash
# Sanitizers and fuzzing for vid2rig (docs: tests/fuzz/CMakeLists.txt, CMakePresets.json).
#  1. the `asan` preset (g++, ASan + UBSan) builds everything and runs the unit tests and the fuzz
#     regression replays (ctest -L 'unit|fuzz') under the sanitizers;
#  2. the `fuzz` preset (clang++-16, libFuzzer + ASan + UBSan) builds the fuzz targets, and each runs
#     for N seconds, seeded from ../shared/data (mocap, rigs, and files made from them with the asan
#     vid2rig) or, without it, from samples/ and tests/data/fuzz/.
# Exits non-zero on any test failure, sanitizer report, crash, timeout or out-of-memory. Crashing
# inputs are kept in build-fuzz/fuzz-work/<target>/crashes/: copy one to tests/data/fuzz/<target>/
# to make it a regression test. Needs `scripts/install-deps.sh --test` (clang-16, libclang-rt-16-dev).
#
#   scripts/sanitize-and-fuzz.sh [--fuzz-seconds N] [--no-asan] [--no-fuzz]
set -euo pipefail

usage() { echo "usage: $0 [--fuzz-seconds N] [--no-asan] [--no-fuzz]" >&2; exit 2; }
fuzz_seconds=60
run_asan=1
run_fuzz=1
while (( $# )); do
  case "$1" in
    --fuzz-seconds) [[ $# -ge 2 && $2 =~ ^[0-9]+$ ]] || usage; fuzz_seconds=$2; shift 2 ;;
    --no-asan) run_asan=0; shift ;;
    --no-fuzz) run_fuzz=0; shift ;;
    -h|--help) echo "usage: $0 [--fuzz-seconds N] [--no-asan] [--no-fuzz]"; exit 0 ;;
    *) usage ;;
  esac
done

repo_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_dir"
shared_data="$repo_dir/../shared/data"
targets=(bvh gltf joints_json)
failures=()
start_s=$SECONDS

# clang-16's sanitizers reject the /usr/bin/llvm-symbolizer symlink; the resolved binary works.
if [[ -z ${ASAN_SYMBOLIZER_PATH:-} ]] && command -v llvm-symbolizer >/dev/null 2>&1; then
  export ASAN_SYMBOLIZER_PATH=$(readlink -f "$(command -v llvm-symbolizer)")
fi
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

step() { echo "== sanitize-and-fuzz: $* ($(( SECONDS - start_s )) s)"; }

if (( run_asan )); then
  step "asan preset: configure + build"
  cmake --preset asan >/dev/null
  cmake --build --preset asan
  step "asan preset: unit tests + fuzz regression replays"
  ctest --preset asan -L 'unit|fuzz' || failures+=("asan ctest")
fi

if (( run_fuzz )); then
  command -v clang++-16 >/dev/null 2>&1 ||
    { echo "sanitize-and-fuzz: clang++-16 missing: run scripts/install-deps.sh --test" >&2; exit 1; }
  step "fuzz preset: configure + build"
  cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz

  work="$repo_dir/build-fuzz/fuzz-work"
  seeds="$work/seeds"
  rm -rf "$seeds"
  mkdir -p "${targets[@]/#/$seeds/}"

  # BVH seeds keep the whole hierarchy but only 4 frames: small inputs fuzz much faster.
  trim_bvh() {
    awk 'BEGIN { n = -1 }
         n < 0 { print } /^[ \t]*MOTION/ { n = 0; next }
         n >= 0 { if ($1 == "Frames:") { print "Frames: 4" } else if (n <= 5) { print }; n++ }' "$1" >"$2"
  }
  step "seeds"
  if [[ -d "$shared_data" ]]; then
    for f in "$shared_data"/mocap/*.bvh; do trim_bvh "$f" "$seeds/bvh/$(basename "$f")"; done
    cp "$shared_data"/rigs/* "$seeds/gltf/"
  else
    echo "sanitize-and-fuzz: $shared_data absent, seeding from samples/ and tests/data/fuzz/"
    for f in samples/*.bvh; do trim_bvh "$f" "$seeds/bvh/$(basename "$f")"; done
  fi
  # Our own outputs seed the glTF and joints targets (and find writer/reader disagreements).
  vid2rig="$repo_dir/build-asan/converter/vid2rig"
  [[ -x $vid2rig ]] || vid2rig="$repo_dir/build/converter/vid2rig"
  if [[ -x $vid2rig ]]; then
    for f in "$seeds"/bvh/*.bvh; do
      name=$(basename "$f" .bvh)
      "$vid2rig" convert "$f" -o "$seeds/joints_json/$name.json" -o "$seeds/gltf/$name.glb" --body-model \
        >/dev/null 2>&1 || true
    done
  else
    echo "sanitize-and-fuzz: no vid2rig built, joints seeds only from tests/data/fuzz/" >&2
  fi
  for t in "${targets[@]}"; do
    [[ -d tests/data/fuzz/$t ]] && cp tests/data/fuzz/"$t"/* "$seeds/$t/" 2>/dev/null || true
  done

  for t in "${targets[@]}"; do
    step "fuzz_$t for $fuzz_seconds s ($(ls "$seeds/$t" | wc -l) seeds)"
    # The corpus grows from run to run; crashes are this run's only.
    rm -rf "$work/$t/crashes"
    mkdir -p "$work/$t/corpus" "$work/$t/crashes"
    # Fork mode goes on after a crash, so one run collects every distinct crash of the time budget.
    log="$work/$t/fuzz.log"
    status=0
    dict=()
    [[ -f tests/fuzz/$t.dict ]] && dict=(-dict="tests/fuzz/$t.dict")
    "build-fuzz/tests/fuzz/fuzz_$t" "${dict[@]}" -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
      -max_total_time="$fuzz_seconds" -timeout=20 -rss_limit_mb=2048 -max_len=262144 \
      -artifact_prefix="$work/$t/crashes/" -print_final_stats=1 \
      "$work/$t/corpus" "$seeds/$t" >"$log" 2>&1 || status=$?
    grep -E '^#[0-9]+: cov|crashes:|DONE|INFO: fuzzed for' "$log" | tail -n 3 || true
    crashes=$(find "$work/$t/crashes" -type f | wc -l)
    if (( status != 0 || crashes > 0 )); then
      failures+=("fuzz_$t: exit $status, $crashes crashing inputs in $work/$t/crashes (log $log)")
    fi
  done
fi

step "done"
if (( ${#failures[@]} )); then
  printf 'sanitize-and-fuzz: FAILED: %s\n' "${failures[@]}" >&2
  exit 1
fi
echo "sanitize-and-fuzz: ok"
