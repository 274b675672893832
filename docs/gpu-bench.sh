#!/usr/bin/env bash
# The GPU frame-time table (issue 10, item 10), for a machine with a real GPU: every method on
# the built-in scene and on GlassVaseFlowers, 60 timed frames at 640x360, p50 and p95 from
# `ommscope bench --json`, and `eval --quick` on the built-in scene. About 5 minutes on an
# H100 once built; nothing here needs ray-tracing cores (our BVH is a compute shader).
#
#   bash docs/gpu-bench.sh [OUT_DIR]     # default: $OUT, else docs/gpu-bench
#
# It first lists the Vulkan adapters and stops if the one wgpu picks is a software one
# (lavapipe/llvmpipe), so a table from a CPU is never taken for a GPU's.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT_DIR=${1:-${OUT:-docs/gpu-bench}}
mkdir -p "$OUT_DIR"
BIN=target/release/ommscope
if [ ! -x "$BIN" ]; then
  cargo build --release --locked
fi
FLOWERS=../shared/scenes/GlassVaseFlowers/GlassVaseFlowers.gltf

{
  date -u
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv 2>/dev/null || true
  vulkaninfo --summary 2>/dev/null | grep -E "deviceName|driverInfo|apiVersion" || true
} | tee "$OUT_DIR/machine.txt"

# The adapter wgpu picks, from a one-frame bench; refuse a software adapter.
"$BIN" bench builtin --methods opaque --frames 1 --warmup 0 --size 64x64 --json \
  >"$OUT_DIR/adapter.json"
ADAPTER=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["tracers"][0])' \
  "$OUT_DIR/adapter.json")
echo "adapter: $ADAPTER" | tee -a "$OUT_DIR/machine.txt"
case "$ADAPTER" in
  *llvmpipe*|*lavapipe*|*"Cpu"*)
    echo "the adapter is a software one; not a GPU table" >&2
    exit 2
    ;;
esac

for scene in builtin "$FLOWERS"; do
  name=$(basename "$scene" .gltf)
  "$BIN" bench "$scene" --methods all --frames 60 --warmup 5 --size 640x360 \
    --traversal both --json >"$OUT_DIR/bench-$name.json"
done
# What the glass costs: the alpha test alone against what the scene calls for.
"$BIN" bench "$FLOWERS" --methods texture,raw4,tree4-cr --frames 60 --warmup 5 --size 640x360 \
  --effects 'alpha-test;auto' --json >"$OUT_DIR/bench-effects-GlassVaseFlowers.json"
"$BIN" eval builtin --quick --out "$OUT_DIR/eval-builtin" >"$OUT_DIR/eval-builtin.log"

# The table: method, traversal, p50 and p95 per scene.
python3 - "$OUT_DIR" <<'PY'
import json, os, sys
out = sys.argv[1]
lines = ["| scene | method | effects | traversal | p50 ms | p95 ms | outliers | × texture |",
         "|---|---|---|---|---:|---:|---:|---:|"]
for f in sorted(os.listdir(out)):
    if not (f.startswith("bench-") and f.endswith(".json")):
        continue
    doc = json.load(open(os.path.join(out, f)))
    for r in doc["rows"]:
        if not r["available"]:
            continue
        ratio = r["ratio_to_texture"]
        effects = ",".join(r.get("effects", [])) or "none"
        lines.append(f"| {doc['scene']} | {r['method']} | {effects} | {r['traversal']} | {r['median_ms']:.3f} "
                     f"| {r['p95_ms']:.3f} | {r['outliers']} | "
                     f"{'—' if ratio is None else f'{ratio:.2f}'} |")
open(os.path.join(out, "table.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
