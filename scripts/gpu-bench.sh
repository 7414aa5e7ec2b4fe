#!/usr/bin/env bash
# The GPU benchmark, in two steps, so that the machine with the GPU builds
# nothing:
#
#   scripts/gpu-bench.sh build   # here: builds the frames bench, copies it to target/gpu-bench/frames
#   scripts/gpu-bench.sh run     # there: runs target/gpu-bench/frames (carry target/gpu-bench over)
#
# `run` times the whole node and each pass with GPU timestamps over 200
# frames back to back (two in flight) after 30 of warm-up, at 1920x1080 and
# 3840x2160, each at the defaults with full, half and quarter resolution,
# with temporal accumulation, and with the deinterleaved sampling pattern, and writes $OUT/frames.md and $OUT/frames.json
# (default out/gpu-bench). It refuses to report when the adapter is not a
# discrete GPU (it prints the adapter and its driver) and never falls back
# to lavapipe: ALLOW=cpu accepts lavapipe (with SIZES=640x360 FRAMES=20, the
# run that checks the script works). It stops after LIMIT_S seconds (480).
# PEAK_GBS sets the device's peak bandwidth for the "% of peak" column; an
# H100 or H200 named by nvidia-smi gets its datasheet figure (H100 SXM 3350,
# H100 PCIe 2000, H200 4800 GB/s).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=target/gpu-bench/frames
step="${1:-}"

case "$step" in
build)
    PROFILE="${PROFILE:-dev}"
    out=$(cargo bench --profile "$PROFILE" --bench frames --no-run --message-format=json \
        | grep '"executable":"[^"]' | grep '"name":"frames"' | tail -1 \
        | sed -e 's/.*"executable":"\([^"]*\)".*/\1/')
    if [ -z "$out" ] || [ ! -x "$out" ]; then
        echo "gpu-bench: the frames bench did not build" >&2
        exit 1
    fi
    mkdir -p target/gpu-bench
    cp "$out" "$BIN"
    # No debug info on the device machine (it keeps the copy small).
    strip "$BIN" 2>/dev/null || true
    echo "built $BIN ($(du -h "$BIN" | cut -f1)); carry target/gpu-bench to the GPU machine"
    ;;
run)
    if [ ! -x "$BIN" ]; then
        echo "gpu-bench: $BIN is missing: run 'scripts/gpu-bench.sh build' first and carry target/gpu-bench" >&2
        exit 1
    fi
    if ! ldconfig -p | grep -q 'libvulkan\.so\.1'; then
        if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
            apt-get update && apt-get install -y libvulkan1
        else
            echo "gpu-bench: the Vulkan loader (libvulkan.so.1) is missing: install libvulkan1" >&2
            exit 1
        fi
    fi
    OUT="${OUT:-out/gpu-bench}"
    mkdir -p "$OUT"
    export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
    export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
    peak="${PEAK_GBS:-}"
    if [ -z "$peak" ] && command -v nvidia-smi >/dev/null; then
        name=$(nvidia-smi --query-gpu=name --format=csv,noheader | head -1)
        echo "nvidia-smi: $name"
        case "$name" in
        *H200*) peak=4800 ;;
        *H100*PCIe*) peak=2000 ;;
        *H100*) peak=3350 ;;
        esac
    fi
    args=(--sizes "${SIZES:-1920x1080,3840x2160}" --frames "${FRAMES:-200}" --warmup "${WARMUP:-30}"
        --json "$OUT/frames.json")
    [ -n "$peak" ] && args+=(--peak-gbs "$peak")
    [ -n "${ALLOW:-}" ] && args+=(--allow-adapter-type "$ALLOW")
    timeout "${LIMIT_S:-480}" "$BIN" "${args[@]}" | tee "$OUT/frames.md"
    echo "wrote $OUT/frames.md and $OUT/frames.json"
    ;;
*)
    echo "usage: scripts/gpu-bench.sh build | run" >&2
    exit 2
    ;;
esac
