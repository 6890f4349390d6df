#!/usr/bin/env python3
"""The NumPy/SciPy peers of two criterion benches, timed the way a user would write them.

    pip install numpy scipy
    python3 benches/peers.py

- rk4_edge_512: one classical RK4 step of EDGE (A = 1, B = 8/-1, z = -1), f32, zero flux,
  on a 512 x 512 blob image, dt = 0.1; the bias B*u + z computed once, as the Rust bench does.
  Twice: with A applied as a 3 x 3 template (scipy.ndimage.correlate, what a simulator of any
  template does), and with EDGE's centre-only A written into the formula by hand.
- step_maxplus_2048: one (max, +) step on 2048 x 2048, f32: scipy.ndimage.grey_dilation with
  the 3 x 3 distance structure (0 at the centre, -1 on the sides, -sqrt 2 on the diagonals),
  then the 20 % obstacle cells set to -inf.

- fill_holes IMAGE.pgm (optional argument): scipy.ndimage.binary_fill_holes on the black of a
  binary PGM, the peer of HOLE (`apply --template HOLE IMAGE.pgm OUT.pgm`); BENCHMARKS.md says
  how the 4096^2 blob image is made. Its output is compared with OUT.pgm when that is given.

Prints the best and the median of the timed runs, in milliseconds. NumPy runs on one thread.
"""

import sys
import time

import numpy as np
from scipy import ndimage


def timed(f, runs):
    f()
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[0] * 1e3, times[len(times) // 2] * 1e3


def rk4_edge(n=512, dt=np.float32(0.1), general=True):
    rng = np.random.default_rng(42)
    coarse = rng.integers(0, 2, (n // 8, n // 8)) == 0
    u = np.where(np.kron(coarse, np.ones((8, 8), dtype=bool)), 1.0, -1.0).astype(np.float32)
    b = np.full((3, 3), -1.0, dtype=np.float32)
    b[1, 1] = 8.0
    bias = ndimage.correlate(u, b, mode="nearest") + np.float32(-1.0)
    a = np.zeros((3, 3), dtype=np.float32)
    a[1, 1] = 1.0
    x = np.zeros((n, n), dtype=np.float32)

    def f(x):
        # dx/dt = -x + A * y + bias, y = clip(x, -1, 1); A is EDGE's (1 at the centre), taken
        # as a template (general) or written in as y itself.
        y = np.clip(x, -1.0, 1.0)
        if general:
            y = ndimage.correlate(y, a, mode="nearest")
        return -x + y + bias

    def step():
        nonlocal x
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    return timed(step, 200)


def step_maxplus(n=2048):
    rng = np.random.default_rng(7)
    blocked = rng.random((n, n)) < 0.2
    x = np.where(blocked, -np.inf, -rng.random((n, n)) * 100).astype(np.float32)
    d = np.float32(np.sqrt(2.0))
    structure = -np.array([[d, 1, d], [1, 0, 1], [d, 1, d]], dtype=np.float32)

    def step():
        y = ndimage.grey_dilation(x, structure=structure, mode="constant", cval=-np.inf)
        y[blocked] = -np.inf
        return y

    return timed(step, 30)


def read_pgm(path):
    """A binary PGM (P5) or a gray PAM (P7), as an array and its largest level."""
    data = open(path, "rb").read()
    if data[:2] == b"P7":
        head, body = data.split(b"ENDHDR\n", 1)
        fields = dict(line.split(b" ", 1) for line in head.split(b"\n")[1:] if b" " in line)
        w, h, top = int(fields[b"WIDTH"]), int(fields[b"HEIGHT"]), int(fields[b"MAXVAL"])
    else:
        magic, size, top, body = data.split(b"\n", 3)
        w, h = map(int, size.split())
        top = int(top)
    return np.frombuffer(body, dtype=">u2" if top > 255 else np.uint8).reshape(h, w), top


def fill_holes(path, ours=None):
    u, top = read_pgm(path)
    black = u < top / 2
    best, median = timed(lambda: ndimage.binary_fill_holes(black), 5)
    differing = None
    if ours is not None:
        y, top = read_pgm(ours)
        differing = int((ndimage.binary_fill_holes(black) != (y < top / 2)).sum())
    return best, median, differing


if __name__ == "__main__":
    if len(sys.argv) > 1:
        best, median, differing = fill_holes(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
        print(f"fill_holes {sys.argv[1]}: best {best:.1f} ms, median {median:.1f} ms", end="")
        print("" if differing is None else f", {differing} pixels differ from {sys.argv[2]}")
        sys.exit(0)
    best, median = rk4_edge()
    print(f"rk4_edge_512 numpy+scipy, A as a template: best {best:.2f} ms, median {median:.2f} ms")
    best, median = rk4_edge(general=False)
    print(f"rk4_edge_512 numpy, A = 1 written in: best {best:.2f} ms, median {median:.2f} ms")
    best, median = step_maxplus()
    print(f"step_maxplus_2048 scipy grey_dilation: best {best:.2f} ms, median {median:.2f} ms")
