#!/usr/bin/env bash
# omniwarp on a machine with a GPU (made for NVIDIA: an H100 or H200 lent for minutes): the
# standard workloads on the GPU at 1080p, 4K and 8K with the device memory's bandwidth measured
# in the same run, then the GPU tests. Prints, per workload, the end-to-end time (upload,
# compute, readback), the compute passes' time and their share of the device's bandwidth.
#
#   bash bench/device.sh                 # build in release here, bench, GPU tests
#   OMNIWARP_BIN=path/to/omniwarp bash bench/device.sh   # a binary built elsewhere (no build)
#
# Environment: SIZES (default 1920x1080,3840x2160,7680x4320), RUNS (7), OUT (the folder the
# results go to; default bench/results/device), SKIP_TESTS=1 (bench only), TEST_TIMEOUT (s,
# default 300). Installs nothing: it needs cargo (unless OMNIWARP_BIN is given), python3 and a
# Vulkan driver (NVIDIA's ICD; `omniwarp devices` lists what it finds). Never resets or
# reconfigures the GPU.
set -euo pipefail
cd "$(dirname "$0")/.."
SIZES=${SIZES:-1920x1080,3840x2160,7680x4320}
RUNS=${RUNS:-7}
OUT=${OUT:-bench/results/device}
mkdir -p "$OUT"
start=$(date +%s)

echo "== the machine"
if command -v nvidia-smi >/dev/null 2>&1; then
  nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.memory --format=csv \
    | tee "$OUT/nvidia-smi.csv"
else
  echo "(no nvidia-smi)"
fi
nproc

BIN=${OMNIWARP_BIN:-}
if [ -z "$BIN" ]; then
  echo "== cargo build --release -p omniwarp-cli"
  cargo build --release -p omniwarp-cli
  BIN=${CARGO_TARGET_DIR:-target}/release/omniwarp
fi
"$BIN" --version
"$BIN" devices | tee "$OUT/devices.txt"

echo "== omniwarp bench --backend gpu --sizes $SIZES --runs $RUNS"
"$BIN" bench --backend gpu --json --sizes "$SIZES" --runs "$RUNS" >"$OUT/bench_gpu.json"
python3 - "$OUT/bench_gpu.json" <<'EOF'
import json, sys
v = json.load(open(sys.argv[1]))
bw = v.get("bandwidth_gbs")
print(f"adapter: {v.get('adapter')}")
print(f"gpu timing: {v.get('gpu_timing')}")
print(f"device memory bandwidth: {bw:.1f} GB/s ({v['bandwidth']['method']})" if bw else
      "device memory bandwidth: not measured")
print(f"{'workload':34} {'size':>10} {'end to end ms':>14} {'gpu ms':>8} {'% of bw':>8}")
for r in v["results"]:
    gpu = r.get("gpu_median_ms")
    pct = r.get("pct_of_bandwidth")
    print(f"{r['workload'] + ' ' + r['variant']:34} {str(r['width']) + 'x' + str(r['height']):>10} "
          f"{r['median_ms']:14.2f} {gpu if gpu is None else format(gpu, '8.2f'):>8} "
          f"{'-' if pct is None else format(pct, '7.1f') + '%':>8}")
EOF

if [ -z "${SKIP_TESTS:-}" ]; then
  echo "== the GPU tests (OMNIWARP_REQUIRE_GPU=1: no adapter is a failure)"
  export OMNIWARP_REQUIRE_GPU=1
  timeout "${TEST_TIMEOUT:-300}" cargo test --release -p omniwarp \
    --test engines --test gpu_kernels --test gpu_models --test frame_loop --test fidelity \
    2>&1 | tee "$OUT/gpu_tests.txt" | grep -E "^test result|FAILED|panicked|error" || true
  grep -q "FAILED\|panicked" "$OUT/gpu_tests.txt" && { echo "GPU tests failed"; exit 1; }
fi
echo "== done in $(($(date +%s) - start)) s; results in $OUT"
