#!/usr/bin/env python3
"""Writes every shared scene and the built-in one as glTF with EXT_mesh_opacity_micromap, reads
each back, and prints the table in docs/gltf-micromaps.md ("Measured").

    cargo build --release && npm ci --prefix tools/gltf-validator
    python3 docs/gltf/run.py [--binary target/release/ommscope]

Per scene and container: the time of `bake SCENE --out OUT` (load, bake at the default
settings, copy, write; the median of 3 runs), the file's size, the micromap triangle records
written, whether `stats OUT --json` gives the counts of `stats SCENE --json`
(`micromaps_source` "file"), the time of that `stats` run, and the Khronos validator's errors
and warnings (the warnings are the source scene's own: the same codes as validating the source).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENES = ["builtin"] + [
    os.path.join(ROOT, "..", "shared", "scenes", n, n + ".gltf")
    for n in ["AlphaBlendModeTest", "GlassBrokenWindow", "GlassVaseFlowers", "StainedGlassLamp"]
]
COUNTS = ["triangles", "masked_triangles", "micro_triangles", "special_triangles",
          "unique_micromaps", "reused_triangles", "raw_bytes", "raw_bytes_without_reuse",
          "levels", "layouts"]


def run(args):
    start = time.perf_counter()
    out = subprocess.run(args, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if out.returncode != 0:
        sys.exit(f"{' '.join(args)} failed:\n{out.stderr}")
    return out, elapsed


def validate(path):
    out = subprocess.run(["node", os.path.join(ROOT, "tools/gltf-validator/validate.mjs"), path],
                         capture_output=True, text=True)
    if out.returncode not in (0, 1):
        sys.exit(out.stderr)
    return json.loads(out.stdout)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", default=os.path.join(ROOT, "target/release/ommscope"))
    binary = parser.parse_args().binary
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for spec in SCENES:
            name = os.path.splitext(os.path.basename(spec))[0]
            source, _ = run([binary, "stats", spec, "--json"])
            source = json.loads(source.stdout)
            for ext in ["glb", "gltf"]:
                out = os.path.join(tmp, f"{name}.{ext}")
                times = [run([binary, "bake", spec, "--out", out])[1] for _ in range(3)]
                read, read_s = run([binary, "stats", out, "--json"])
                read = json.loads(read.stdout)
                same = read["micromaps_source"] == "file" and all(
                    read[k] == source[k] for k in COUNTS)
                report = validate(out)
                codes = sorted({m["code"] for m in report["messages"]})
                rows.append({
                    "scene": name, "file": ext,
                    "bake_write_s": statistics.median(times),
                    "bytes": os.path.getsize(out),
                    "records": (read.get("micromaps_file") or {}).get("records"),
                    "masked": read["masked_triangles"],
                    "same_counts": same,
                    "stats_s": read_s,
                    "errors": report["errors"], "warnings": report["warnings"],
                    "warning_codes": codes,
                })
    print("| scene | file | bake + write (s) | size (bytes) | records | masked triangles "
          "| same counts as the bake | `stats` on it (s) | validator errors | warnings |")
    print("|---|---|---:|---:|---:|---:|---|---:|---:|---|")
    for r in rows:
        warn = f"{r['warnings']} ({', '.join(r['warning_codes'])})" if r["warnings"] else "0"
        print(f"| {r['scene']} | .{r['file']} | {r['bake_write_s']:.2f} | {r['bytes']} "
              f"| {r['records']} | {r['masked']} | {'yes' if r['same_counts'] else 'NO'} "
              f"| {r['stats_s']:.2f} | {r['errors']} | {warn} |")
    print()
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
