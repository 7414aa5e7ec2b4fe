#!/usr/bin/env bash
# The benchmark run for a machine with a real GPU (written for an NVIDIA card;
# works on any Vulkan adapter, lavapipe included): the whole node and each pass
# at 1080p and 4K against the copy floor, the node's GPU memory, and the quick
# accuracy sweep, as JSON and Markdown under $OUT (default out/gpu-bench).
#
#   scripts/gpu-bench.sh            # release build, then the runs
#   RUNS=5 QUICK=0 scripts/gpu-bench.sh   # fewer runs, no sweep
#
# Installs the Vulkan loader when it is missing (Debian/Ubuntu, as root); the
# NVIDIA driver itself must already be there (its ICD json in
# /usr/share/vulkan/icd.d or /etc/vulkan/icd.d). Needs no network otherwise
# when the cargo registry is already populated (or target/ was carried over).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-out/gpu-bench}"
RUNS="${RUNS:-15}"
QUICK="${QUICK:-1}"
PROFILE="${PROFILE:-release}"
mkdir -p "$OUT"

if ! ldconfig -p | grep -q 'libvulkan\.so\.1'; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get update && apt-get install -y libvulkan1
    else
        echo "the Vulkan loader (libvulkan.so.1) is missing: install libvulkan1" >&2
        exit 1
    fi
fi
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"

cargo build --profile "$PROFILE" --benches
bench() { cargo bench --profile "$PROFILE" --bench "$@"; }

for size in "1920 1080" "3840 2160"; do
    set -- $size
    name="timings_${1}x${2}"
    bench timings -- --width "$1" --height "$2" --runs "$RUNS" --json "$OUT/$name.json" | tee "$OUT/$name.md"
done
if [ "$QUICK" = 1 ]; then
    bench sweep -- --quick --out "$OUT/sweep" | tail -n 40 | tee "$OUT/sweep.log"
fi
echo "wrote $OUT"
