#!/usr/bin/env python3
"""Why the exponential cue is not rendered as a shift along one axis: a measurement.

On the ray through pixel b, depth t = V.x, and for any axis D with V_D != 0,

    exp(-R t) = exp(-c x_D) * exp(c b_D),    c = R / V_D,

so the cued image is, in the continuum, the plain projection of q exp(-c x_D) times a
per-pixel exp(c b_D). In the Fourier renderer only axis D would then carry a complex
(shifted) kernel, the other two the plain real one: about a plain view's cost.

But fvr's contract (shared/DESIGN.md section 2) is the *discrete* model: the DTFT of
q_x exp(-R V.x) sampled on the slice grid and inverse-DFT'd. The single-axis form is the
same only if the band-limited (Dirichlet) interpolation in the image plane commutes with
the ramp exp(c (b - b_x)_D), which it does not. This script measures the gap with no kernel
error at all: both images by brute-force DTFT, in float64.

    benches/.venv/bin/python benches/single_axis_cue.py [--n 24]

Needs numpy: any Python with it, e.g. benches/.venv (`benches/peers/run.sh --help` makes it).
Takes about a minute at N = 24 on two cores.
"""

from __future__ import annotations

import argparse
import sys

try:
    import numpy as np
except ImportError:
    sys.exit("single_axis_cue.py needs numpy: benches/peers/run.sh --help makes benches/.venv")


def camera(v, up_hint=(0.0, 1.0, 0.0)):
    """DESIGN section 2: right = normalize(V x U), up = right x V."""
    v = np.asarray(v, float)
    v = v / np.linalg.norm(v)
    right = np.cross(v, up_hint)
    right /= np.linalg.norm(right)
    return v, right, np.cross(right, v)


def centred_points(n):
    """World positions of the voxels (x fastest), centred on the origin."""
    c = np.arange(n) - (n - 1) / 2
    z, y, x = np.meshgrid(c, c, c, indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], 1)


def image(weighted, points, right, up, width, lgrid):
    """DTFT of the weighted samples on the L x L slice grid, inverse DFT at pixel centres."""
    a = np.arange(-lgrid // 2, lgrid // 2) / lgrid
    ka, kb = np.meshgrid(a, a, indexing="ij")
    k = (ka[..., None] * right + kb[..., None] * up).reshape(-1, 3)
    spectrum = (np.exp(-2j * np.pi * (k @ points.T)) @ weighted).reshape(lgrid, lgrid)
    c = np.arange(width) - (width - 1) / 2
    cols = np.exp(2j * np.pi * np.outer(a, c))  # along right: column c sits at +c
    rows = np.exp(2j * np.pi * np.outer(a, -c))  # along up: row r sits at -(r - (W-1)/2)
    return (rows.T @ spectrum.T @ cols).real, c


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=24, help="volume side (default 24)")
    args = ap.parse_args()
    n = args.n
    rng = np.random.default_rng(1)
    pts = centred_points(n)

    def blobs(s):
        q = np.zeros(len(pts))
        for _ in range(6):
            mu = rng.uniform(-n / 4, n / 4, 3)
            q += np.exp(-((pts - mu) ** 2).sum(1) / (2 * s * s))
        return q

    parity = (pts + (n - 1) / 2).round().astype(int).sum(1) % 2
    volumes = [
        ("blobs sigma 2", blobs(2.0)),
        ("blobs sigma 1.5", blobs(1.5)),
        ("white noise", rng.standard_normal(len(pts))),
        ("checkerboard", np.where(parity == 0, 1.0, -1.0)),
    ]
    width = n + n % 2
    lgrid = 2 * width  # at least the projected extent (n sqrt 3)
    print(f"N = {n}, image {width}^2, slice grid {lgrid}^2; relative L2 of single-axis - exact")
    print("| volume | view | R N = 1 | R N = 2 | R N = 8 |")
    print("|---|---|---|---|---|")
    for name, q in volumes:
        for view in [(0.31, 0.52, 0.79), (1.0, 1.0, 1.0), (0.2, 0.3, 0.93)]:
            v, right, up = camera(view)
            d = int(np.argmax(np.abs(v)))
            cells = []
            for rn in [1.0, 2.0, 8.0]:
                r = rn / n
                exact, c = image(q * np.exp(-r * (pts @ v)), pts, right, up, width, lgrid)
                k = r / v[d]
                single, _ = image(q * np.exp(-k * pts[:, d]), pts, right, up, width, lgrid)
                b_d = (-c)[:, None] * up[d] + c[None, :] * right[d]  # pixel (row, col)
                single *= np.exp(k * b_d)
                gap = np.linalg.norm(single - exact) / np.linalg.norm(exact)
                cells.append(f"{gap:.1e}")
            label = "(" + ", ".join(f"{x:.2f}" for x in v) + ")"
            print(f"| {name} | {label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
