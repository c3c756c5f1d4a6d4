#!/usr/bin/env bash
# Installs what vid2rig needs on Debian 12 (bookworm): build and runtime packages, and with --test the
# external clients the integration tests drive (Blender, assimp CLI, Node + the Khronos glTF-Validator)
# and the fuzzing toolchain (clang-16).
# Idempotent: when every package is already installed apt is not touched, so a re-run takes seconds.
#
#   scripts/install-deps.sh          build + runtime
#   scripts/install-deps.sh --test   also the test clients (and the accuracy report's plotting)
set -euo pipefail

usage() { echo "usage: $0 [--test]" >&2; exit 2; }
with_tests=0
for arg in "$@"; do
  case "$arg" in
    --test) with_tests=1 ;;
    -h|--help) echo "usage: $0 [--test]"; exit 0 ;;
    *) usage ;;
  esac
done

repo_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

packages=(build-essential cmake ninja-build pkg-config libopencv-dev opencv-data libtinygltf-dev
          libglm-dev libassimp-dev nlohmann-json3-dev libcli11-dev libfmt-dev libgtest-dev
          libbenchmark-dev ffmpeg python3 python3-numpy)
if (( with_tests )); then
  # Blender has no Recommends on bookworm, so --no-install-recommends still gives a working headless
  # `blender --background`; its glTF importer needs python3-numpy (above).
  packages+=(blender assimp-utils)
  # The accuracy report's pictures (tests/bench/accuracy.py, docs/accuracy.md).
  packages+=(python3-matplotlib)
  # Fuzzing (scripts/sanitize-and-fuzz.sh): clang 16 with its libFuzzer/ASan runtime; Debian's default
  # clang 14 cannot compile libstdc++ 12's std::expected. llvm gives llvm-symbolizer for readable stacks.
  packages+=(clang-16 libclang-rt-16-dev llvm)
  # A newer node from elsewhere is fine; only install Debian's when there is none.
  command -v node >/dev/null 2>&1 || packages+=(nodejs npm)
fi

sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null 2>&1 || { echo "install-deps.sh: not root and no sudo" >&2; exit 1; }
  sudo_cmd=(sudo)
fi

is_installed() {
  [[ $(dpkg-query -W -f='${db:Status-Status}' "$1" 2>/dev/null) == installed ]]
}

missing=()
for p in "${packages[@]}"; do
  is_installed "$p" || missing+=("$p")
done

if (( ${#missing[@]} )); then
  echo "install-deps.sh: installing ${missing[*]}"
  log=$(mktemp)
  trap 'rm -f "$log"' EXIT
  if ! { "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq &&
         "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
           --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
    tail -n 30 "$log" >&2
    echo "install-deps.sh: apt-get failed" >&2
    exit 1
  fi
fi

if (( with_tests )); then
  command -v node >/dev/null 2>&1 || { echo "install-deps.sh: node still missing" >&2; exit 1; }
  command -v npm >/dev/null 2>&1 || { echo "install-deps.sh: npm missing (node present without npm)" >&2; exit 1; }
  tools_dir="$repo_dir/tests/tools"
  if [[ -f "$tools_dir/package.json" ]]; then
    npm_args=(--prefix "$tools_dir" --no-audit --no-fund --loglevel=error)
    # npm writes node_modules/.package-lock.json on every install: newer than the manifests = up to date.
    stamp="$tools_dir/node_modules/.package-lock.json"
    if [[ -f "$stamp" && "$stamp" -nt "$tools_dir/package.json" &&
          ( ! -f "$tools_dir/package-lock.json" || "$stamp" -nt "$tools_dir/package-lock.json" ) ]]; then
      :
    elif [[ -f "$tools_dir/package-lock.json" ]]; then
      npm ci "${npm_args[@]}" >/dev/null
    else
      npm install "${npm_args[@]}" >/dev/null
    fi
  else
    echo "install-deps.sh: $tools_dir/package.json missing" >&2
    exit 1
  fi
fi
echo "install-deps.sh: ok"
