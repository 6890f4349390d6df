#!/usr/bin/env bash
# Regenerates the Golly fixtures of tests/golly.rs: seeded random soups as RLE files, and the
# population bgolly reports after every generation. Needs bgolly (apt-get install golly).
set -euo pipefail
cd "$(dirname "$0")"
command -v bgolly >/dev/null || { echo "regenerate.sh: bgolly not found (apt-get install golly)" >&2; exit 1; }
python3 - <<'PY'
# A seeded LCG, so that the soups are the same on every machine.
cases = [
    # name, rule as written in the file, grid, width, height, density %, generations
    ("life_torus_16", "B3/S23", "T", 16, 16, 35, 100),
    ("life_torus_40x30", "B3/S23", "T", 40, 30, 30, 100),
    ("life_torus_64", "B3/S23", "T", 64, 64, 50, 100),
    ("life_plane_40x30", "B3/S23", "P", 40, 30, 30, 100),
    ("life_plane_64", "B3/S23", "P", 64, 64, 20, 100),
    ("life_old_notation_torus_32", "23/3", "T", 32, 32, 35, 100),
    ("highlife_torus_48", "B36/S23", "T", 48, 48, 30, 100),
    ("highlife_plane_33x47", "B36/S23", "P", 33, 47, 40, 100),
    ("daynight_torus_40", "B3678/S34678", "T", 40, 40, 50, 100),
    ("daynight_plane_41x29", "B3678/S34678", "P", 41, 29, 45, 100),
    ("seeds_torus_50", "B2/S", "T", 50, 50, 5, 60),
    ("seeds_plane_30", "B2/S", "P", 30, 30, 8, 60),
    ("life34_torus_37", "B34/S34", "T", 37, 37, 30, 100),
    ("life_torus_100x80", "B3/S23", "T", 100, 80, 30, 100),
]
state = 20261213
def rand():
    global state
    state = (state * 6364136223846793005 + 1442695040888963407) % (1 << 64)
    return state >> 33
for name, rule, kind, w, h, density, gens in cases:
    rows = []
    for _ in range(h):
        row = "".join("o" if rand() % 100 < density else "b" for _ in range(w))
        rows.append(row)
    # Run-length encode each row.
    body = []
    for row in rows:
        out, k = "", 0
        while k < len(row):
            run = 1
            while k + run < len(row) and row[k + run] == row[k]:
                run += 1
            out += (str(run) if run > 1 else "") + row[k]
            k += run
        body.append(out)
    text = "#C seeded soup for tests/golly.rs\n"
    text += "#CXRLE Pos=%d,%d\n" % (-(w // 2), -(h // 2))
    text += "x = %d, y = %d, rule = %s:%s%d,%d\n" % (w, h, rule, kind, w, h)
    line = ""
    for i, r in enumerate(body):
        token = r + ("$" if i + 1 < len(body) else "!")
        if len(line) + len(token) > 70:
            text += line + "\n"
            line = ""
        line += token
    text += line + "\n"
    open(name + ".rle", "w").write(text)
    open(name + ".gens", "w").write(str(gens) + "\n")
PY
for f in *.rle; do
    name="${f%.rle}"
    gens=$(cat "$name.gens")
    bgolly -m "$gens" "$f" | grep -E '^[0-9]+: [0-9,]+$' | tr -d ',' > "$name.pop"
    rm "$name.gens"
    echo "$name: $(tail -n 1 "$name.pop")"
done
bgolly --help 2>&1 | head -n 1 > GOLLY_VERSION
