#!/usr/bin/env python3
"""`mapf` side by side with LaCAM3 (Kei18/lacam3), the state of the art, on instances made here.

    python3 benches/lacam3.py LACAM3_DIR ARGPARSE_DIR [--quick]

LACAM3_DIR is a snapshot of github.com/Kei18/lacam3 (its main.cpp and lacam3/), ARGPARSE_DIR
one of github.com/p-ranav/argparse (its include/). Neither is part of this repository: LaCAM3
is built here with `g++ -O3 -std=c++17` (it needs no cmake) into the system's temporary
directory, never into the checkout. Without the snapshots the script says so and exits 0.

The instances: random distinct starts and goals in the largest 4-connected component of a
Moving AI map (`benches/random_scen.py`, seed 1), one for each kind of map. Both solvers get
the same scen file. For each instance and solver: the time to the first solution (ours:
`--time-limit 0`, the run's whole time with the fields; LaCAM3: `--no-star`, its comp_time),
and the sum of costs and makespan after 1 s and 10 s of refinement (`--time-limit 1|10`;
LaCAM3 `-t 1|10`), with each run's peak resident memory. Prints a Markdown table.

LaCAM3 runs its refiners and its PIBT samples on threads (4 and 10 by default); `mapf`
searches on one. Both see the machine's cores. `--quick` runs only the first solution and 1 s.
"""

import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "..", "shared", "data", "movingai", "mapf")
OURS = os.path.join(ROOT, "target", "release", "examples", "mapf")

# (map, agents): every kind of map of the benchmark.
INSTANCES = [
    ("Berlin_1_256", 1000),  # city
    ("den312d", 300),  # game
    ("lak303d", 300),  # game
    ("ost003d", 500),  # game
    ("maze-32-32-4", 100),  # maze
    ("room-32-32-4", 100),  # room
    ("random-32-32-20", 200),  # random
    ("random-64-64-20", 500),  # random
    ("empty-48-48", 500),  # empty
    ("warehouse-20-40-10-2-2", 1000),  # warehouse
]


def build(lacam3, argparse, out):
    sources = [os.path.join(lacam3, "main.cpp")] + sorted(
        os.path.join(lacam3, "lacam3", "src", f)
        for f in os.listdir(os.path.join(lacam3, "lacam3", "src"))
        if f.endswith(".cpp")
    )
    cmd = ["g++", "-O3", "-std=c++17", "-I", os.path.join(lacam3, "lacam3", "include"),
           "-I", os.path.join(argparse, "include"), *sources, "-o", out, "-lpthread"]
    subprocess.run(cmd, check=True)


def timed(cmd):
    """Runs cmd under /usr/bin/time; returns (stdout, stderr, peak KiB)."""
    p = subprocess.run(["/usr/bin/time", "-f", "PEAK %M", *cmd], capture_output=True, text=True)
    peak = int(re.findall(r"PEAK (\d+)", p.stderr)[-1])
    return p.stdout, p.stderr, peak


def ours(map_path, scen, n, limit):
    out, _, peak = timed([OURS, map_path, scen, "--agents", str(n), "--time-limit", str(limit)])
    last = out.strip().splitlines()[-1]
    m = re.match(r"agents \d+, solved (\d+)/(\d+), makespan (\S+), sum of costs (\S+)", last)
    t = float(re.search(r" in ([\d.]+) s;", out).group(1))
    solved = m.group(1) == m.group(2)
    return {"solved": solved, "soc": m.group(4), "makespan": m.group(3), "time": t, "peak": peak}


def theirs(binary, map_path, scen, n, limit, first, work):
    result = os.path.join(work, "result.txt")
    cmd = [binary, "-m", map_path, "-i", scen, "-N", str(n), "-t", str(limit), "-o", result]
    if first:
        cmd.append("--no-star")
    _, _, peak = timed(cmd)
    fields = dict(line.split("=", 1) for line in open(result).read().splitlines() if "=" in line)
    solved = fields.get("solved") == "1"
    return {"solved": solved, "soc": fields.get("soc", "-") if solved else "-",
            "makespan": fields.get("makespan", "-") if solved else "-",
            "time": int(fields.get("comp_time", "0")) / 1000, "peak": peak}


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quick = "--quick" in sys.argv
    if len(args) != 2 or not all(os.path.exists(os.path.join(a)) for a in args):
        print("lacam3.py: no LaCAM3 or argparse snapshot given; nothing to compare "
              "(usage: python3 benches/lacam3.py LACAM3_DIR ARGPARSE_DIR)")
        return 0
    lacam3, argparse = args
    if not os.path.exists(os.path.join(lacam3, "main.cpp")):
        print(f"lacam3.py: {lacam3} holds no main.cpp; nothing to compare")
        return 0
    work = os.path.join(tempfile.gettempdir(), "cnn-lacam3")
    os.makedirs(work, exist_ok=True)
    binary = os.path.join(work, "lacam3")
    build(lacam3, argparse, binary)
    subprocess.run(["cargo", "build", "--release", "--example", "mapf"], cwd=ROOT, check=True)
    limits = [1] if quick else [1, 10]
    head = "| map | agents | lower bound | first: ours | first: LaCAM3 |"
    rule = "|---|---:|---:|---:|---:|"
    for s in limits:
        head += f" SoC {s} s: ours | SoC {s} s: LaCAM3 | ratio |"
        rule += "---:|---:|---:|"
    head += " makespan: ours / LaCAM3 | peak MiB: ours / LaCAM3 |"
    rule += "---|---|"
    print(head)
    print(rule)
    for name, n in INSTANCES:
        map_path = os.path.join(DATA, f"{name}.map")
        scen = os.path.join(work, f"{name}-{n}.scen")
        subprocess.run([sys.executable, os.path.join(ROOT, "benches", "random_scen.py"),
                        map_path, str(n), "1", scen], check=True)
        o0 = ours(map_path, scen, n, 0)
        t0 = theirs(binary, map_path, scen, n, 10, True, work)
        out, _, _ = timed([OURS, map_path, scen, "--agents", str(n)])
        lb = re.search(r"lower bound of the sum of costs (\d+)", out).group(1)

        def first(r):
            return f"{r['time']:.3f} s" if r["solved"] else "unsolved"

        row = f"| {name} | {n} | {lb} | {first(o0)} | {first(t0)} |"
        last = None
        for s in limits:
            o, t = ours(map_path, scen, n, s), theirs(binary, map_path, scen, n, s, False, work)
            ratio = (f"{int(o['soc']) / int(t['soc']):.3f}"
                     if o["solved"] and t["solved"] else "-")
            row += f" {o['soc']} | {t['soc']} | {ratio} |"
            last = (o, t)
        o, t = last
        row += (f" {o['makespan']} / {t['makespan']} |"
                f" {o['peak'] / 1024:.0f} / {t['peak'] / 1024:.0f} |")
        print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
