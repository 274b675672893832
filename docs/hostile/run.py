#!/usr/bin/env python3
"""Issue 14's hostile inputs, made afresh and run through the binary: each case under a 3 GiB
address-space cap (RLIMIT_AS) and a 60 s deadline, printing its exit code, wall time and the
first error line, as a Markdown table (and JSON with --json).

    cargo build --release && python3 docs/hostile/run.py [--bin target/release/ommscope] [--json]

Everything is written into a fresh temporary folder, which is removed at the end. No input is
read from outside it except /dev/zero (the device case).
"""
import argparse, base64, json, os, resource, shutil, struct, subprocess, sys, tempfile, time, zlib


def png(width, height, alpha):
    """An RGBA8 PNG whose alpha at (x, y) is alpha(x, y) (0..255)."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    rows = b"".join(
        b"\0" + b"".join(bytes((200, 200, 200, alpha(x, y))) for x in range(width))
        for y in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def data_uri(mime, data):
    return f"data:{mime};base64," + base64.b64encode(data).decode()


def quad(span, wrap=10497, image_uri=None):
    """A MASK quad (two triangles) whose UVs span `span` repeats of a 16x16 noise texture."""
    positions = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)
    uvs = struct.pack("<8f", 0, 0, span, 0, span, span, 0, span)
    indices = struct.pack("<6H", 0, 1, 2, 0, 2, 3)
    blob = positions + uvs + indices
    noise = lambda x, y: (x * 73 + y * 151 + x * y * 31) % 256
    image = {"uri": image_uri} if image_uri else {"uri": data_uri("image/png", png(16, 16, noise))}
    return {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob), "uri": data_uri("application/octet-stream", blob)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 12},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "images": [image],
        "samplers": [{"wrapS": wrap, "wrapT": wrap}],
        "textures": [{"source": 0, "sampler": 0}],
        "materials": [{"alphaMode": "MASK", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "meshes": [{"name": "Quad", "primitives": [
            {"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }


def instancing_bomb(nodes=10_000, triangles=65_536):
    """One mesh of `triangles` triangles over a 256x257 vertex grid, drawn by `nodes` nodes."""
    side = 256
    positions = b"".join(struct.pack("<3f", x, y, 0) for y in range(side + 1) for x in range(side + 1))
    idx = []
    for y in range(side):
        for x in range(side):
            if len(idx) // 3 >= triangles:
                break
            a = y * (side + 1) + x
            idx += [a, a + 1, a + side + 1]
    indices = struct.pack(f"<{len(idx)}I", *idx)
    blob = positions + indices
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob), "uri": data_uri("application/octet-stream", blob)}],
        "bufferViews": [{"buffer": 0, "byteLength": len(positions)},
                        {"buffer": 0, "byteOffset": len(positions), "byteLength": len(indices)}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": (side + 1) ** 2, "type": "VEC3",
             "min": [0, 0, 0], "max": [side, side, 0]},
            {"bufferView": 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"}],
        "meshes": [{"name": "Bomb", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "nodes": [{"mesh": 0, "translation": [0, 0, i]} for i in range(nodes)],
        "scenes": [{"nodes": list(range(nodes))}],
    }
    return doc


def cycle_without_scenes():
    doc = quad(1)
    doc.pop("scenes"), doc.pop("scene")
    doc["nodes"] = [{"name": "A", "children": [1]}, {"name": "B", "children": [2]},
                    {"name": "C", "children": [0], "mesh": 0}]
    return doc


def huge_positions():
    doc = quad(1)
    blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    blob = struct.pack("<12f", 0, 0, 0, 1e30, 0, 0, 1e30, 1e30, 0, 0, 1e30, 0) + blob[48:]
    doc["buffers"][0]["uri"] = data_uri("application/octet-stream", blob)
    doc["accessors"][0]["max"] = [1e30, 1e30, 0]
    return doc


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/ommscope")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    binary = os.path.abspath(args.bin)
    work = tempfile.mkdtemp(prefix="ommscope-hostile-")
    outside = tempfile.mkdtemp(prefix="ommscope-outside-")
    try:
        def scene(name, doc):
            path = os.path.join(work, name)
            with open(path, "w") as f:
                json.dump(doc, f)
            return path

        with open(os.path.join(outside, "leaf.png"), "wb") as f:
            f.write(png(16, 16, lambda x, y: 255 * ((x + y) % 2)))
        os.mkfifo(os.path.join(work, "fifo.png"))
        good = os.path.join(work, "good.omm")
        cases = [
            ("quad, 10^3 repeats, level 12", ["stats", scene("q3.gltf", quad(1e3)), "--level", "12"]),
            ("quad, 10^4 repeats, level 12", ["stats", scene("q4.gltf", quad(1e4)), "--level", "12"]),
            ("quad, 10^5 repeats, level 12", ["stats", scene("q5.gltf", quad(1e5)), "--level", "12"]),
            ("quad, 10^7 repeats, auto level", ["stats", scene("q7.gltf", quad(1e7))]),
            ("quad, 10^7 repeats, clamp, auto", ["stats", scene("q7c.gltf", quad(1e7, 33071))]),
            ("quad, 10^7 mirrored, level 12", ["stats", scene("q7m.gltf", quad(1e7, 33648)), "--level", "12"]),
            ("10^4 nodes x 65 536 triangles", ["stats", scene("bomb.gltf", instancing_bomb())]),
            ("image file:///dev/zero", ["stats", scene("zero.gltf", quad(1, image_uri="file:///dev/zero"))]),
            ("image /dev/zero, --allow-outside-files",
             ["stats", scene("zero2.gltf", quad(1, image_uri="/dev/zero")), "--allow-outside-files"]),
            ("image is a FIFO", ["stats", scene("fifo.gltf", quad(1, image_uri="fifo.png"))]),
            ("image outside the folder",
             ["stats", scene("out.gltf", quad(1, image_uri=os.path.join(outside, "leaf.png")))]),
            ("tree lookup /dev/zero", ["tree", "lookup", "--level", "1", "/dev/zero"]),
            ("node cycle, no scenes", ["stats", scene("cycle.gltf", cycle_without_scenes())]),
            ("positions of 1e30", ["render", scene("huge.gltf", huge_positions()), "--cpu",
                                    "--out", os.path.join(work, "huge.png")]),
            (".omm given as a scene", ["stats", good]),
            ("missing file", ["stats", os.path.join(work, "nope.glb")]),
            ("bench index --points 10^12", ["bench", "index", "--points", "1000000000000"]),
            ("bench index --points 0", ["bench", "index", "--points", "0"]),
            ("render --out x.gif", ["render", "builtin", "--out", os.path.join(work, "x.gif")]),
            ("bake X.glb --out X.glb", ["bake", os.path.join(work, "builtin.glb"), "--out",
                                        os.path.join(work, "builtin.glb")]),
        ]
        subprocess.run([binary, "generate", "builtin", "--out", os.path.join(work, "builtin.glb")],
                       check=True, capture_output=True)
        subprocess.run([binary, "bake", "builtin", "--level", "4", "--out", good], check=True,
                       capture_output=True)
        cap = 3 << 30
        rows = []
        for name, argv in cases:
            def limit():
                resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
            start = time.monotonic()
            try:
                p = subprocess.Popen([binary] + argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, preexec_fn=limit, cwd=work)
                out, err = p.communicate(timeout=60)
                code = p.returncode
            except subprocess.TimeoutExpired:
                p.kill()
                out, err = p.communicate()
                code = "timeout"
            seconds = time.monotonic() - start
            err = err.decode(errors="replace").replace(work, "$DIR").replace(outside, "$OUT")
            first = next((l for l in err.splitlines() if l.startswith("error")), "")
            if not first and code == 0:
                first = "ok: " + out.decode(errors="replace").splitlines()[0] if out else "ok"
            rows.append({"case": name, "exit": code, "seconds": round(seconds, 3), "message": first})
        if args.json:
            print(json.dumps(rows, indent=1))
        else:
            print("| case | exit | seconds | message |")
            print("|---|---|---|---|")
            for r in rows:
                msg = r["message"].replace("|", "\\|")
                if len(msg) > 220:
                    msg = msg[:217] + "..."
                print(f"| {r['case']} | {r['exit']} | {r['seconds']:.2f} | {msg} |")
    finally:
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(outside, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
