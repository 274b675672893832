#!/bin/bash
# Usage: build the old binary (git worktree add /tmp/old 7db4fe5; cargo build --release there) as /tmp/ommscope-old
# and this checkout's as /tmp/ommscope-new, then: bash docs/effects-ab.sh
# Old against new on the default GPU tracer (here lavapipe), alternating, builtin (median ms).
for round in 1 2 3 4 5; do
  for b in old new; do
    /tmp/ommscope-$b bench builtin --methods texture,raw4,tree4-cr --frames 20 --warmup 3 --size 320x180 --json 2>/dev/null \
      | python3 -c "import json,sys; d=json.load(sys.stdin); print('$b', d['tracers'][0][:60], ' '.join(f\"{r['method']}={r['median_ms']:.2f}\" for r in d['rows']))"
  done
done
