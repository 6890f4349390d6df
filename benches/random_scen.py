#!/usr/bin/env python3
"""A Moving AI scen file of N random distinct starts and distinct goals in the largest
4-connected component of a map: the instances of BENCHMARKS.md's memory section.

    python3 benches/random_scen.py MAP.map N SEED OUT.scen
"""
import random
import sys
from collections import deque


def main():
    path, n, seed, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    lines = open(path).read().split("\n")
    height = int(lines[1].split()[1])
    width = int(lines[2].split()[1])
    grid = lines[4 : 4 + height]
    free = {(r, c) for r in range(height) for c in range(width) if grid[r][c] in ".G"}
    seen, largest = set(), []
    for cell in sorted(free):
        if cell in seen:
            continue
        component, queue = [], deque([cell])
        seen.add(cell)
        while queue:
            r, c = queue.popleft()
            component.append((r, c))
            for near in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if near in free and near not in seen:
                    seen.add(near)
                    queue.append(near)
        if len(component) > len(largest):
            largest = component
    largest.sort()
    rng = random.Random(seed)
    starts, goals = rng.sample(largest, n), rng.sample(largest, n)
    name = path.split("/")[-1]
    with open(out, "w") as f:
        f.write("version 1\n")
        for (sr, sc), (gr, gc) in zip(starts, goals):
            f.write(f"0\t{name}\t{width}\t{height}\t{sc}\t{sr}\t{gc}\t{gr}\t0\n")


if __name__ == "__main__":
    main()
