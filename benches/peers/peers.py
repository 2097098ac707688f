#!/usr/bin/env python3
"""Peer benchmark for fvr: per-view speed and error of FINUFFT and ducc0, plus FFTW.

Each peer computes the same thing fvr computes for one view (conventions of
shared/DESIGN.md section 2):

  * the DTFT  Q(k) = sum_x a_x exp(-2 pi i k.x)  of a float32 volume a[z][y][x]
    whose voxel (ix,iy,iz) sits at x = (ix-(nx-1)/2, iy-(ny-1)/2, iz-(nz-1)/2),
  * sampled on the L x L slice k = (a/L) right + (b/L) up, a, b in [-L/2, L/2),
  * followed by the inverse 2D FFT of that slice (real part = the image).

See README.md beside this file for the exact conventions, the view formula and
what is timed.  Run it through run.sh, which sets up the venv.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

# --------------------------------------------------------------------------
# Optional peers: imported lazily so that a missing library only drops its rows.
# --------------------------------------------------------------------------

try:
    import finufft  # type: ignore
except Exception as e:  # pragma: no cover - reported in the output
    finufft = None
    FINUFFT_IMPORT_ERROR = repr(e)
else:
    FINUFFT_IMPORT_ERROR = None

try:
    import ducc0  # type: ignore
    import ducc0.fft  # type: ignore
    import ducc0.nufft  # type: ignore
except Exception as e:  # pragma: no cover
    ducc0 = None
    DUCC0_IMPORT_ERROR = repr(e)
else:
    DUCC0_IMPORT_ERROR = None

try:
    import pyfftw  # type: ignore
except Exception as e:  # pragma: no cover
    pyfftw = None
    PYFFTW_IMPORT_ERROR = repr(e)
else:
    PYFFTW_IMPORT_ERROR = None


DEFAULT_TOLS = "1e-2,1e-3,3e-4,1e-4,1e-6"
VOLUME_SEED = 20250601
N_BLOBS = 20
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
UP_SWITCH = 0.99  # |V . (0,1,0)| above this -> up hint (0,0,1)


# ==========================================================================
# Inputs: volume, views, slice points
# ==========================================================================

def make_volume(n: int, seed: int = VOLUME_SEED, nblobs: int = N_BLOBS) -> tuple[np.ndarray, list]:
    """Sum of Gaussian blobs, a[z][y][x] float32, deterministic from `seed`.

    Blob j: amplitude A in [0.5, 1.5], width s in [1.5, 4] voxels, centre mu with
    each component uniform in [-lim, lim], lim = max(0, min(0.35 n, n/2 - 4 s - 1)),
    i.e. at least 4 s + 1 voxels from every face.  Drawn in that order
    (A, s, mu_x, mu_y, mu_z) per blob from numpy.random.default_rng(seed).
    """
    rng = np.random.default_rng(seed)
    c = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    vol = np.zeros((n, n, n), dtype=np.float64)
    blobs = []
    for _ in range(nblobs):
        amp = rng.uniform(0.5, 1.5)
        s = rng.uniform(1.5, 4.0)
        lim = max(0.0, min(0.35 * n, n / 2.0 - 4.0 * s - 1.0))
        mu = rng.uniform(-lim, lim, size=3)  # (x, y, z)
        gx = np.exp(-((c - mu[0]) ** 2) / (2 * s * s))
        gy = np.exp(-((c - mu[1]) ** 2) / (2 * s * s))
        gz = np.exp(-((c - mu[2]) ** 2) / (2 * s * s))
        vol += amp * gz[:, None, None] * gy[None, :, None] * gx[None, None, :]
        blobs.append({"amp": amp, "s": s, "mu_xyz": mu.tolist()})
    return vol.astype(np.float32), blobs


def fibonacci_views(nviews: int) -> np.ndarray:
    """(nviews, 3) float64 unit directions V = (x, y, z).

    i = 0..n-1:  z = 1 - (2 i + 1)/n,  r = sqrt(1 - z^2),  phi = i * pi * (3 - sqrt 5),
                 V = (r cos phi, r sin phi, z).
    """
    i = np.arange(nviews, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / nviews
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = i * GOLDEN_ANGLE
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def view_frame(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """right = normalize(V x U), up = right x V, U = (0,1,0) or (0,0,1) if |V_y| > 0.99."""
    u = np.array([0.0, 1.0, 0.0]) if abs(v[1]) <= UP_SWITCH else np.array([0.0, 0.0, 1.0])
    right = np.cross(v, u)
    right /= np.linalg.norm(right)
    up = np.cross(right, v)
    return right, up


def slice_points(views: np.ndarray, L: int) -> np.ndarray:
    """(nviews, L*L, 3) float64 frequencies k = (kx, ky, kz) in cycles per voxel.

    Point p = ib * L + ia of a view is k = (fa[ia] right + fa[ib] up) / L with
    fa = numpy.fft.fftfreq(L, 1/L) = (0, 1, ..., L/2-1, -L/2, ..., -1): the slice
    is stored in FFT order, so its inverse 2D FFT needs no shift.
    """
    fa = np.fft.fftfreq(L, 1.0 / L)
    out = np.empty((len(views), L * L, 3))
    for j, v in enumerate(views):
        right, up = view_frame(v)
        k = (fa[None, :, None] * right[None, None, :] + fa[:, None, None] * up[None, None, :]) / L
        out[j] = k.reshape(L * L, 3)
    return out


def mode_offset(n: int) -> float:
    """d = n//2 - (n-1)/2: 0.5 for even n, 0 for odd.

    FINUFFT/ducc0 (modeord 0 / fft_order False) give array index i the integer
    mode m = i - n//2, i.e. they compute sum a exp(-2 pi i k.m).  Our position is
    x = i - (n-1)/2 = m + d, so  Q(k) = exp(-2 pi i k.d) * [library result].
    """
    return n // 2 - (n - 1) / 2.0


def point_phase(k: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """exp(-2 pi i (kx dx + ky dy + kz dz)) for k (..., 3) = (kx, ky, kz); shape = (nz, ny, nx)."""
    nz, ny, nx = shape
    d = np.array([mode_offset(nx), mode_offset(ny), mode_offset(nz)])
    return np.exp(-2j * np.pi * (k @ d))


def brute_dtft(vol: np.ndarray, k: np.ndarray, chunk: int = 64) -> np.ndarray:
    """Exact DTFT at points k (M, 3) (separable sums, float64/complex128)."""
    nz, ny, nx = vol.shape
    cx = np.arange(nx) - (nx - 1) / 2.0
    cy = np.arange(ny) - (ny - 1) / 2.0
    cz = np.arange(nz) - (nz - 1) / 2.0
    a = vol.astype(np.float64)
    out = np.empty(len(k), dtype=np.complex128)
    for s in range(0, len(k), chunk):
        kk = k[s:s + chunk]
        ex = np.exp(-2j * np.pi * np.outer(kk[:, 0], cx))  # (m, nx)
        ey = np.exp(-2j * np.pi * np.outer(kk[:, 1], cy))
        ez = np.exp(-2j * np.pi * np.outer(kk[:, 2], cz))
        t = a.reshape(nz * ny, nx) @ ex.T  # (nz*ny, m)
        t = np.einsum("zyp,py->zp", t.reshape(nz, ny, -1), ey)
        out[s:s + chunk] = np.einsum("zp,pz->p", t, ez)
    return out


def rel_l2(x: np.ndarray, ref: np.ndarray) -> float:
    x = np.asarray(x, dtype=np.complex128 if np.iscomplexobj(x) else np.float64)
    return float(np.linalg.norm(x - ref) / np.linalg.norm(ref))


# ==========================================================================
# Helpers: timing, fd capture, machine info
# ==========================================================================

def med(xs):
    return float(np.median(xs)) if len(xs) else float("nan")


_libc = None


def _cflush():
    global _libc
    try:
        if _libc is None:
            _libc = ctypes.CDLL(None)
        _libc.fflush(None)
    except Exception:
        pass


@contextlib.contextmanager
def capture_fd1():
    """Capture what C/C++ code prints on fd 1 (FINUFFT debug, ducc0 verbosity)."""
    sys.stdout.flush()
    _cflush()
    saved = os.dup(1)
    buf = {"text": ""}
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            yield buf
        finally:
            sys.stdout.flush()
            _cflush()
            os.dup2(saved, 1)
            os.close(saved)
            tmp.seek(0)
            buf["text"] = tmp.read().decode("utf-8", "replace")


def machine_info() -> dict:
    info = {"platform": platform.platform(), "python": sys.version.split()[0],
            "nproc": os.cpu_count()}
    try:
        txt = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in txt.splitlines():
            key, _, val = line.partition(":")
            key, val = key.strip(), val.strip()
            if key in ("Model name", "CPU(s)", "Core(s) per socket", "Socket(s)",
                       "Thread(s) per core", "L2 cache", "L3 cache", "Hypervisor vendor"):
                info[key] = val
        flags = ""
        for line in txt.splitlines():
            if line.startswith("Flags:"):
                flags = line
        info["avx2"] = " avx2" in flags
        info["avx512f"] = " avx512f" in flags
    except Exception as e:  # pragma: no cover
        info["lscpu_error"] = repr(e)
    try:
        mem = open("/proc/meminfo").read().split("\n")[0]
        info["meminfo"] = " ".join(mem.split())
    except Exception:
        pass
    return info


def versions() -> dict:
    v = {"numpy": np.__version__, "python": sys.version.split()[0]}
    v["finufft"] = getattr(finufft, "__version__", None) if finufft else f"unavailable: {FINUFFT_IMPORT_ERROR}"
    v["ducc0"] = getattr(ducc0, "__version__", None) if ducc0 else f"unavailable: {DUCC0_IMPORT_ERROR}"
    v["pyfftw"] = getattr(pyfftw, "__version__", None) if pyfftw else f"unavailable: {PYFFTW_IMPORT_ERROR}"
    if pyfftw is None:
        try:
            import scipy
            v["scipy"] = scipy.__version__
        except Exception:
            v["scipy"] = None
    return v


def git_rev() -> str | None:
    try:
        here = os.path.dirname(os.path.abspath(__file__))
        return subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10).stdout.strip() or None
    except Exception:
        return None


def log(*a):
    print(*a, file=sys.stderr, flush=True)


# ==========================================================================
# Image step shared by every peer
# ==========================================================================

class ImageStep:
    """Inverse 2D FFT of slices (nv, L, L) -> real images, ducc0.fft.c2c, nthreads threads.

    image[r, c] = Re( (1/L^2) sum_{ib, ia} S[ib, ia] exp(+2 pi i (ib r + ia c)/L) ),
    slices and images both in FFT order (pixel (0,0) is the projection of the volume
    centre; numpy.fft.fftshift the image to display it).
    """

    def __init__(self, nv: int, L: int, cdtype, threads: int):
        self.c = np.empty((nv, L, L), dtype=cdtype)
        self.r = np.empty((nv, L, L), dtype=np.float32 if cdtype == np.complex64 else np.float64)
        self.threads = threads

    def __call__(self, slices: np.ndarray, nv: int | None = None) -> np.ndarray:
        nv = self.c.shape[0] if nv is None else nv
        out = self.c[:nv]
        if ducc0 is not None:
            ducc0.fft.c2c(slices[:nv], axes=(1, 2), forward=False, inorm=2, out=out, nthreads=self.threads)
        else:  # pragma: no cover
            out[...] = np.fft.ifft2(slices[:nv], axes=(1, 2))
        np.copyto(self.r[:nv], out.real)
        return self.r[:nv]


def reference_image(slice0: np.ndarray, L: int) -> np.ndarray:
    return np.fft.ifft2(slice0.reshape(L, L)).real



# ==========================================================================
# Noise: the machine is shared.  /proc/stat busy time minus this process's own CPU
# time = CPU that other processes used ("foreign", in cores) while a block was timed.
# ==========================================================================

class CpuMeter:
    def __init__(self):
        self.hz = os.sysconf("SC_CLK_TCK")

    def snap(self):
        try:
            with open("/proc/stat") as f:
                v = [int(x) for x in f.readline().split()[1:]]
            busy = (v[0] + v[1] + v[2] + v[5] + v[6]) / self.hz  # user nice system irq softirq
            steal = (v[7] if len(v) > 7 else 0) / self.hz
        except Exception:  # pragma: no cover - not Linux
            busy = steal = float("nan")
        t = os.times()
        return time.perf_counter(), busy, t.user + t.system, steal

    @staticmethod
    def foreign(a, b):
        dw = max(b[0] - a[0], 1e-9)
        return max(0.0, ((b[1] - a[1]) - (b[2] - a[2])) / dw), max(0.0, (b[3] - a[3]) / dw)

    def wait_quiet(self, thresh, max_wait, window=0.5):
        t0 = time.perf_counter()
        while True:
            a = self.snap()
            time.sleep(window)
            f, _ = self.foreign(a, self.snap())
            waited = time.perf_counter() - t0
            if f <= thresh or waited >= max_wait:
                return waited, f


# ==========================================================================
# Peers.  Each run_* times one block (one round of one configuration) and returns
# its raw samples; aggregate() merges the blocks of all rounds.
# ==========================================================================

PREC = {"single": (np.float32, np.complex64), "double": (np.float64, np.complex128)}


class Ctx:
    """Everything a peer run needs, built once per precision."""

    def __init__(self, vol, pts, L, threads, prec, ref_slice, ref_img, meter):
        self.shape = vol.shape
        self.nv = pts.shape[0]
        self.L = L
        self.M = L * L
        self.threads = threads
        self.prec = prec
        self.ref_slice, self.ref_img, self.meter = ref_slice, ref_img, meter
        rdt, cdt = PREC[prec]
        self.rdt, self.cdt = rdt, cdt
        t = time.perf_counter()
        self.grid = vol.astype(cdt)  # complex copy of the volume (both libraries take complex input)
        self.grid_ms = 1e3 * (time.perf_counter() - t)
        t = time.perf_counter()
        self.phase = point_phase(pts, self.shape).astype(cdt)  # (nv, M): exp(-2 pi i k.d)
        self.phase_ms = 1e3 * (time.perf_counter() - t)
        flat = pts.reshape(-1, 3)
        # FINUFFT python: setpts(x, y, z) pairs x with numpy axis 0 (= our z), z with axis 2 (= our x).
        self.fin_xyz = tuple(np.ascontiguousarray(2 * np.pi * flat[:, j], dtype=rdt) for j in (2, 1, 0))
        # ducc0: coord[:, j] pairs with grid axis j: (kz, ky, kx), periodicity 1.
        self.ducc_coord = np.ascontiguousarray(flat[:, ::-1], dtype=rdt)
        self.out = np.empty((self.nv, self.M), dtype=cdt)
        self.slices = self.out.reshape(self.nv, L, L)
        self.image = ImageStep(self.nv, L, cdt, threads)

    def errors(self, slice0, img0):
        return {"error_slice": rel_l2(slice0, self.ref_slice),
                "error_image": rel_l2(np.asarray(img0).reshape(-1), self.ref_img.reshape(-1))}


def parse_finufft_debug(txt: str) -> dict:
    import re
    d = {}
    m = re.search(r"upsampfac=([0-9.]+)", txt)
    if m:
        d["upsampfac_used"] = float(m.group(1))
    m = re.search(r"sigma=([0-9.]+): chose ns=(\d+)", txt)
    if m:
        d["upsampfac_used"] = float(m.group(1))
        d["kernel_width"] = int(m.group(2))
    m = re.search(r"\(nf1,nf2,nf3\)=\((\d+),(\d+),(\d+)\)", txt)
    if m:
        d["fine_grid"] = [int(m.group(i)) for i in (1, 2, 3)]
    m = re.search(r"kerformula=(\d+)", txt)
    if m:
        d["kerformula"] = int(m.group(1))
    m = re.search(r"tot FFT:\s*([0-9.e+-]+) s", txt)
    if m:
        d["internal_fft_ms_first_call"] = 1e3 * float(m.group(1))
    m = re.search(r"tot interp:\s*([0-9.e+-]+) s", txt)
    if m:
        d["internal_interp_ms_first_call"] = 1e3 * float(m.group(1))
    return d


def parse_ducc_verbose(txt: str) -> dict:
    import re
    d = {}
    m = re.search(r"oversampled grid=\((\d+)x(\d+)x(\d+)\), supp=(\d+)", txt)
    if m:
        d["fine_grid"] = [int(m.group(i)) for i in (1, 2, 3)]
        d["kernel_width"] = int(m.group(4))
    m = re.search(r"\+- FFT\s*:\s*[0-9.]+% \(([0-9.]+)s\)", txt)
    if m:
        d["internal_fft_ms_first_call"] = 1e3 * float(m.group(1))
    m = re.search(r"\+- interpolation\s*:\s*[0-9.]+% \(([0-9.]+)s\)", txt)
    if m:
        d["internal_interp_ms_first_call"] = 1e3 * float(m.group(1))
    return d


def finufft_opts(ctx: Ctx, upsampfac, fftw: str) -> dict:
    o = {"nthreads": ctx.threads, "modeord": 0}
    if upsampfac is not None:
        o["upsampfac"] = float(upsampfac)
    o["fftw"] = 0 if fftw == "measure" else 64  # FFTW_MEASURE = 0, FFTW_ESTIMATE = 64 (library default)
    return o


def _finufft_plan(ctx, tol, opts, debug=False):
    return finufft.Plan(2, ctx.shape, n_trans=1, eps=tol, isign=-1, dtype=np.dtype(ctx.cdt).name,
                        **({"debug": 1} if debug else {}), **opts)


def run_finufft(ctx: Ctx, mode, tol, upsampfac, fftw, reps, nviews):
    """batch: one plan, all views' points set once, one execute per rep.
    single: one plan; per view setpts(view) + execute, setpts counted in the per-view time."""
    opts = finufft_opts(ctx, upsampfac, fftw)
    M = ctx.M
    pts_info = ctx.fin_xyz if mode == "batch" else tuple(a[:M] for a in ctx.fin_xyz)
    out_info = ctx.out.reshape(-1) if mode == "batch" else ctx.out[0]
    # Info pass (untimed): debug output tells upsampfac, kernel width, fine grid.  Its plan
    # creation is the cold one (FFTW_MEASURE planning happens here; later plans reuse wisdom).
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        with capture_fd1() as cap:
            t0 = time.perf_counter()
            p = _finufft_plan(ctx, tol, opts, debug=True)
            first_plan_ms = 1e3 * (time.perf_counter() - t0)
            p.setpts(*pts_info)
            p.execute(ctx.grid, out=out_info)
        warns = sorted(set(str(x.message) for x in w))
    info = parse_finufft_debug(cap["text"])
    del p
    b = {"info": info, "warnings": warns, "first_plan_ms": first_plan_ms}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        p = _finufft_plan(ctx, tol, opts)
        t1 = time.perf_counter()
        b["plan_ms"] = 1e3 * (t1 - t0)
        S = {"total": [], "nufft": [], "phase": [], "ifft2": [], "setpts": []}
        if mode == "batch":
            nv = ctx.nv
            out = ctx.out.reshape(-1)
            p.setpts(*ctx.fin_xyz)
            b["setpts_ms"] = 1e3 * (time.perf_counter() - t1)
            b["prepare_ms"] = b["plan_ms"] + b["setpts_ms"]
            p.execute(ctx.grid, out=out)  # warm-up
            m0 = ctx.meter.snap()
            for _ in range(reps):
                t_a = time.perf_counter()
                p.execute(ctx.grid, out=out)
                t_b = time.perf_counter()
                ctx.out *= ctx.phase
                t_c = time.perf_counter()
                img = ctx.image(ctx.slices)
                t_d = time.perf_counter()
                S["total"].append((t_d - t_a) / nv); S["nufft"].append((t_b - t_a) / nv)
                S["phase"].append((t_c - t_b) / nv); S["ifft2"].append((t_d - t_c) / nv)
            m1 = ctx.meter.snap()
            img0 = img[0].copy()
        else:
            b["prepare_ms"] = b["plan_ms"]
            xyz = [tuple(a[v * M:(v + 1) * M] for a in ctx.fin_xyz) for v in range(nviews)]
            p.setpts(*xyz[0])
            p.execute(ctx.grid, out=ctx.out[0])  # warm-up
            img0 = None
            m0 = ctx.meter.snap()
            for _ in range(reps):
                for v in range(nviews):
                    t_a = time.perf_counter()
                    p.setpts(*xyz[v])
                    t_b = time.perf_counter()
                    p.execute(ctx.grid, out=ctx.out[v])
                    t_c = time.perf_counter()
                    ctx.out[v] *= ctx.phase[v]
                    t_d = time.perf_counter()
                    img = ctx.image(ctx.slices[v:v + 1], 1)
                    t_e = time.perf_counter()
                    if img0 is None:
                        img0 = img[0].copy()
                    S["total"].append(t_e - t_a); S["setpts"].append(t_b - t_a); S["nufft"].append(t_c - t_a)
                    S["phase"].append(t_d - t_c); S["ifft2"].append(t_e - t_d)
            m1 = ctx.meter.snap()
    del p
    b["foreign"], b["steal"] = ctx.meter.foreign(m0, m1)
    b["samples"] = S
    b.update(ctx.errors(ctx.out[0], img0))
    return b


def ducc_sigma(variant):
    return (1.19, 2.51) if variant == "default" else (1.99, 2.01)


def run_ducc(ctx: Ctx, mode, tol, variant, reps, nviews):
    """batch: ducc0.nufft.plan over all views' points (prepare), plan.u2nu per rep.
    single: ducc0.nufft.u2nu per view (sorting, deconvolution, FFT, interpolation all per call)."""
    smin, smax = ducc_sigma(variant)
    M = ctx.M
    b = {}
    S = {"total": [], "nufft": [], "phase": [], "ifft2": []}
    if mode == "batch":
        nv = ctx.nv
        out = ctx.out.reshape(-1)
        t0 = time.perf_counter()
        p = ducc0.nufft.plan(nu2u=False, coord=ctx.ducc_coord, grid_shape=ctx.shape, epsilon=tol,
                             nthreads=ctx.threads, sigma_min=smin, sigma_max=smax, periodicity=1.0,
                             fft_order=False)
        b["prepare_ms"] = b["plan_ms"] = 1e3 * (time.perf_counter() - t0)
        with capture_fd1() as cap:  # info pass = warm-up
            p.u2nu(grid=ctx.grid, forward=True, verbosity=1, out=out)
        m0 = ctx.meter.snap()
        for _ in range(reps):
            t_a = time.perf_counter()
            p.u2nu(grid=ctx.grid, forward=True, out=out)
            t_b = time.perf_counter()
            ctx.out *= ctx.phase
            t_c = time.perf_counter()
            img = ctx.image(ctx.slices)
            t_d = time.perf_counter()
            S["total"].append((t_d - t_a) / nv); S["nufft"].append((t_b - t_a) / nv)
            S["phase"].append((t_c - t_b) / nv); S["ifft2"].append((t_d - t_c) / nv)
        m1 = ctx.meter.snap()
        img0 = img[0].copy()
        del p
    else:
        b["prepare_ms"] = 0.0
        coords = [ctx.ducc_coord[v * M:(v + 1) * M] for v in range(nviews)]
        kw = dict(grid=ctx.grid, forward=True, epsilon=tol, nthreads=ctx.threads, sigma_min=smin,
                  sigma_max=smax, periodicity=1.0)
        with capture_fd1() as cap:  # info pass = warm-up
            ducc0.nufft.u2nu(coord=coords[0], out=ctx.out[0], verbosity=1, **kw)
        img0 = None
        m0 = ctx.meter.snap()
        for _ in range(reps):
            for v in range(nviews):
                t_a = time.perf_counter()
                ducc0.nufft.u2nu(coord=coords[v], out=ctx.out[v], **kw)
                t_b = time.perf_counter()
                ctx.out[v] *= ctx.phase[v]
                t_c = time.perf_counter()
                img = ctx.image(ctx.slices[v:v + 1], 1)
                t_d = time.perf_counter()
                if img0 is None:
                    img0 = img[0].copy()
                S["total"].append(t_d - t_a); S["nufft"].append(t_b - t_a)
                S["phase"].append(t_c - t_b); S["ifft2"].append(t_d - t_c)
        m1 = ctx.meter.snap()
    b["info"] = parse_ducc_verbose(cap["text"])
    b["foreign"], b["steal"] = ctx.meter.foreign(m0, m1)
    b["samples"] = S
    b.update(ctx.errors(ctx.out[0], img0))
    return b


def aggregate(key: dict, blocks: list[dict], thresh: float) -> dict:
    """Merge the blocks (rounds) of one configuration.  Samples from blocks in which other
    processes used at most `thresh` cores count; if there is none, the quietest block does
    and the row is flagged noisy."""
    quiet = [b for b in blocks if b["foreign"] <= thresh]
    use = quiet if quiet else [min(blocks, key=lambda b: b["foreign"])]

    def cat(name, bs):
        return [x for b in bs for x in b["samples"].get(name, [])]

    row = dict(key)
    tot = cat("total", use)
    row["ms_per_view"] = 1e3 * med(tot)
    row["ms_per_view_min"] = 1e3 * min(cat("total", blocks))
    row["ms_per_view_median_all_rounds"] = 1e3 * med(cat("total", blocks))
    for name in ("nufft", "setpts", "phase", "ifft2"):
        xs = cat(name, use)
        if xs:
            row[f"{name}_ms_per_view"] = 1e3 * med(xs)
    row["prepare_ms"] = med([b["prepare_ms"] for b in use])
    for name in ("plan_ms", "setpts_ms"):
        xs = [b[name] for b in use if name in b]
        if xs:
            row[name] = med(xs)
    if "first_plan_ms" in blocks[0]:
        row["first_plan_ms"] = blocks[0]["first_plan_ms"]
    row["error_slice"] = blocks[0]["error_slice"]
    row["error_image"] = blocks[0]["error_image"]
    row["error_spread_across_rounds"] = max(abs(b["error_slice"] - row["error_slice"]) for b in blocks)
    row["samples"] = len(tot)
    row["rounds_used"] = len(use)
    row["rounds"] = len(blocks)
    row["foreign_cpu_per_round"] = [round(b["foreign"], 3) for b in blocks]
    row["steal_per_round"] = [round(b["steal"], 3) for b in blocks]
    row["noisy"] = not quiet
    row.update(blocks[0].get("info", {}))
    if blocks[0].get("warnings"):
        row["warnings"] = blocks[0]["warnings"]
    return row


# ==========================================================================
# 3D FFT of the zero-padded volume
# ==========================================================================

class FftBench:
    """r2c / c2c 3D FFT of the volume zero-padded to pad^3; plans made once, timed per round."""

    def __init__(self, vol, pad, threads, flags):
        self.cases = []
        n = vol.shape[0]
        lo = (pad - n) // 2
        shape = (pad, pad, pad)
        self.vol_sum = float(vol.astype(np.float64).sum())

        def filled(x):
            x[...] = 0
            x[lo:lo + n, lo:lo + n, lo:lo + n] = vol
            return x

        if pyfftw is not None:
            for kind, idt, odt in (("r2c", "float32", "complex64"), ("c2c", "complex64", "complex64"),
                                   ("c2c", "complex128", "complex128")):
                oshape = shape if kind == "c2c" else (pad, pad, pad // 2 + 1)
                inp = pyfftw.empty_aligned(shape, dtype=idt)
                out = pyfftw.empty_aligned(oshape, dtype=odt)
                log(f"  pyfftw {kind} {idt} {pad}^3: planning {flags} ...")
                t0 = time.perf_counter()
                plan = pyfftw.FFTW(inp, out, axes=(0, 1, 2), direction="FFTW_FORWARD", flags=(flags,),
                                   threads=threads)
                plan_ms = 1e3 * (time.perf_counter() - t0)
                filled(inp)
                self.cases.append(({"peer": "fftw (pyfftw)", "transform": f"{kind} {idt}->{odt}",
                                    "size": list(shape), "flags": flags, "threads": threads,
                                    "plan_ms": plan_ms}, plan.execute, out, (inp, plan)))
        else:  # fallback, labelled
            import scipy.fft as sfft
            for kind, idt in (("r2c", np.float32), ("c2c", np.complex64), ("c2c", np.complex128)):
                x = filled(np.zeros(shape, dtype=idt))
                res = {}
                if kind == "r2c":
                    def f(x=x, res=res):
                        res["out"] = sfft.rfftn(x, workers=threads)
                else:
                    def f(x=x, res=res):
                        res["out"] = sfft.fftn(x, workers=threads)
                self.cases.append(({"peer": "scipy.fft (FALLBACK: pyfftw unavailable)",
                                    "transform": f"{kind} {np.dtype(idt).name}", "size": list(shape),
                                    "threads": threads}, f, res, (x,)))
        if ducc0 is not None:  # for comparison: the FFT that ducc0.nufft uses internally
            for kind, idt in (("r2c", np.float32), ("c2c", np.complex64), ("c2c", np.complex128)):
                x = filled(np.zeros(shape, dtype=idt))
                if kind == "r2c":
                    out = np.empty((pad, pad, pad // 2 + 1), dtype=np.complex64)
                    f = lambda x=x, out=out: ducc0.fft.r2c(x, axes=(0, 1, 2), forward=True, out=out, nthreads=threads)
                else:
                    out = np.empty(shape, dtype=idt)
                    f = lambda x=x, out=out: ducc0.fft.c2c(x, axes=(0, 1, 2), forward=True, out=out, nthreads=threads)
                self.cases.append(({"peer": "ducc0.fft", "transform": f"{kind} {np.dtype(idt).name}",
                                    "size": list(shape), "threads": threads}, f, out, (x,)))
        self.blocks = [[] for _ in self.cases]

    def run_round(self, meter, reps, thresh, max_wait):
        for i, (desc, fn, out, _keep) in enumerate(self.cases):
            meter.wait_quiet(thresh, max_wait)
            fn()  # warm-up
            ts = []
            m0 = meter.snap()
            for _ in range(reps):
                a = time.perf_counter()
                fn()
                ts.append(time.perf_counter() - a)
            m1 = meter.snap()
            f, st = meter.foreign(m0, m1)
            self.blocks[i].append({"samples": {"total": ts}, "foreign": f, "steal": st})
            log(f"  {desc['peer']} {desc['transform']}: {1e3 * med(ts):.1f} ms (foreign {f:.2f} cores)")

    def rows(self, thresh):
        rows = []
        for (desc, fn, out, _keep), blocks in zip(self.cases, self.blocks):
            if not blocks:
                continue
            quiet = [b for b in blocks if b["foreign"] <= thresh]
            use = quiet if quiet else [min(blocks, key=lambda b: b["foreign"])]
            ts = [t for b in use for t in b["samples"]["total"]]
            allts = [t for b in blocks for t in b["samples"]["total"]]
            r = dict(desc)
            r.update({"ms": 1e3 * med(ts), "ms_min": 1e3 * min(allts), "ms_median_all_rounds": 1e3 * med(allts),
                      "samples": len(ts), "rounds_used": len(use), "rounds": len(blocks),
                      "foreign_cpu_per_round": [round(b["foreign"], 3) for b in blocks], "noisy": not quiet})
            o = out.get("out") if isinstance(out, dict) else out
            if o is not None:  # sanity: the DC term is the sum of the volume
                dc = complex(o[0, 0, 0])
                r["dc_check"] = bool(abs(dc - self.vol_sum) <= 1e-3 * abs(self.vol_sum) + 1e-3)
            rows.append(r)
        return rows


# ==========================================================================
# Checks
# ==========================================================================

def convention_check(threads: int) -> dict:
    """N=16 (and odd N=15): full-slice brute-force DTFT vs FINUFFT/ducc0 with and without the phase."""
    res = {}
    for n in (16, 15):
        vol, _ = make_volume(n, nblobs=6)
        views = fibonacci_views(8)[[0, 3, 5]]
        L = 2 * n if n % 2 == 0 else 2 * n + 2
        pts = slice_points(views, L).reshape(-1, 3)
        exact = brute_dtft(vol, pts)
        ph = point_phase(pts, vol.shape)
        grid = vol.astype(np.complex128)
        r = {"L": L, "points": int(len(pts)), "phase_offset": mode_offset(n)}
        if finufft is not None:
            p = finufft.Plan(2, vol.shape, eps=1e-14, isign=-1, dtype="complex128", nthreads=threads)
            p.setpts(2 * np.pi * pts[:, 2], 2 * np.pi * pts[:, 1], 2 * np.pi * pts[:, 0])
            raw = p.execute(grid)
            r["finufft_with_phase"] = rel_l2(raw * ph, exact)
            r["finufft_without_phase"] = rel_l2(raw, exact)
        if ducc0 is not None:
            raw = ducc0.nufft.u2nu(grid=grid, coord=np.ascontiguousarray(pts[:, ::-1]), forward=True,
                                   epsilon=1e-13, nthreads=threads, periodicity=1.0)
            r["ducc0_with_phase"] = rel_l2(raw * ph, exact)
            r["ducc0_without_phase"] = rel_l2(raw, exact)
        res[f"N={n}"] = r
    return res


def make_reference(vol, pts0, threads, nbrute):
    """FINUFFT double, tol 1e-14, upsampfac 2 on view 0, checked against brute force on nbrute points."""
    ref = {}
    t = time.perf_counter()
    if finufft is not None:
        p = finufft.Plan(2, vol.shape, eps=1e-14, isign=-1, dtype="complex128", nthreads=threads, upsampfac=2.0)
        p.setpts(2 * np.pi * pts0[:, 2], 2 * np.pi * pts0[:, 1], 2 * np.pi * pts0[:, 0])
        s = p.execute(vol.astype(np.complex128)) * point_phase(pts0, vol.shape)
        ref["source"] = "finufft double tol=1e-14 upsampfac=2.0"
    else:  # pragma: no cover
        s = ducc0.nufft.u2nu(grid=vol.astype(np.complex128), coord=np.ascontiguousarray(pts0[:, ::-1]),
                             forward=True, epsilon=3e-14, nthreads=threads, periodicity=1.0)
        s = s * point_phase(pts0, vol.shape)
        ref["source"] = "ducc0 double eps=3e-14 (finufft unavailable)"
    ref["ms"] = 1e3 * (time.perf_counter() - t)
    rng = np.random.default_rng(7)
    idx = rng.choice(len(pts0), size=min(nbrute, len(pts0)), replace=False)
    extra = np.argsort(-np.abs(pts0).max(axis=1))[:8]  # the slice corners: largest |k_i|
    idx = np.unique(np.concatenate([idx, extra]))
    t = time.perf_counter()
    exact = brute_dtft(vol, pts0[idx])
    ref["brute_points"] = int(len(idx))
    ref["brute_ms"] = 1e3 * (time.perf_counter() - t)
    ref["brute_rel_l2"] = rel_l2(s[idx], exact)
    ref["brute_max_abs_over_max"] = float(np.max(np.abs(s[idx] - exact)) / np.max(np.abs(exact)))
    if ducc0 is not None and finufft is not None:
        d = ducc0.nufft.u2nu(grid=vol.astype(np.complex128), coord=np.ascontiguousarray(pts0[:, ::-1]),
                             forward=True, epsilon=3e-14, nthreads=threads, periodicity=1.0)
        ref["ducc0_eps3e-14_vs_ref_rel_l2"] = rel_l2(d * point_phase(pts0, vol.shape), s)
    return s, ref


# ==========================================================================
# Output
# ==========================================================================

def fmt_e(x):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.1e}"


def print_tables(doc):
    m = doc["machine"]
    c = doc["config"]
    print(f"\nfvr peer benchmark  {doc['date']}")
    print(f"machine: {m.get('Model name')}  CPUs={m.get('CPU(s)')}  threads used={c['threads']}")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in doc["versions"].items()))
    print(f"N={c['n']}  L={c['L']}  views={c['views']}  points/view={c['L'] ** 2}  rounds={c['rounds']}  "
          f"batch reps/round={c['reps']}  single: {c['single_views']} views x {c['single_reps']}/round")
    cc = doc.get("convention_check")
    if cc:
        for k, r in cc.items():
            print(f"convention check {k}: " + "  ".join(f"{a}={b:.1e}" for a, b in r.items()
                                                       if isinstance(b, float) and a != "phase_offset"))
    ref = doc.get("reference")
    if ref:
        print(f"reference: {ref['source']}; vs brute-force DTFT on {ref['brute_points']} points: "
              f"rel L2 {ref['brute_rel_l2']:.1e}"
              + (f"; vs ducc0 eps 3e-14: {ref['ducc0_eps3e-14_vs_ref_rel_l2']:.1e}"
                 if "ducc0_eps3e-14_vs_ref_rel_l2" in ref else ""))
    print("ms/view = median over quiet rounds; nufft/ifft2 = parts of it; '*' = no quiet round (noisy)")
    print()
    hdr = (f"{'peer':8} {'mode':6} {'prec':6} {'tol':>6} {'variant':30} {'ms/view':>8} {'min':>7} "
           f"{'nufft':>7} {'ifft2':>6} {'prep ms':>8} {'err slice':>9} {'err img':>9} {'w':>3} {'grid':>5}")
    print(hdr)
    print("-" * len(hdr))
    for r in doc["results"]:
        mode = r["mode"].split()[0]
        if "error" in r:
            print(f"{r['peer']:8} {mode:6} {r['precision']:6} {r['tol']:6.0e} {r['variant']:30} n/a: {r['error'][:70]}")
            continue
        g = r.get("fine_grid", [None])[0]
        star = "*" if r.get("noisy") else " "
        print(f"{r['peer']:8} {mode:6} {r['precision']:6} {r['tol']:6.0e} {r['variant']:30} "
              f"{r['ms_per_view']:7.2f}{star} {r['ms_per_view_min']:7.2f} {r['nufft_ms_per_view']:7.2f} "
              f"{r['ifft2_ms_per_view']:6.2f} {r['prepare_ms']:8.0f} {fmt_e(r['error_slice']):>9} "
              f"{fmt_e(r['error_image']):>9} {r.get('kernel_width', ''):>3} {g if g else '':>5}")
    if doc.get("fft"):
        print()
        print(f"{'3D FFT':42} {'size':>12} {'median ms':>10} {'min ms':>8} {'plan ms':>8}")
        for r in doc["fft"]:
            star = "*" if r.get("noisy") else " "
            print(f"{r['peer'] + ' ' + r['transform']:42} {'x'.join(map(str, r['size'])):>12} "
                  f"{r['ms']:9.1f}{star} {r['ms_min']:8.1f} {r.get('plan_ms', float('nan')):8.0f}")
    print()


def markdown_tables(doc) -> str:
    """Markdown summary of a results JSON (used for README.md): ms/view and slice error per tol."""
    out = []
    c = doc["config"]
    tols = c["tols"]
    m = doc["machine"]
    out.append(f"{doc['date']}, {m.get('Model name')}, {m.get('CPU(s)')} CPUs "
               f"({m.get('Hypervisor vendor', 'bare metal')} guest), threads={c['threads']}; "
               + ", ".join(f"{k} {v}" for k, v in doc["versions"].items() if k != "python")
               + f"; N={c['n']}, L={c['L']}, {c['views']} views, {doc.get('rounds_done', c['rounds'])} rounds.")
    out.append("")
    out.append("Cells: ms per view (median of quiet rounds) / relative L2 error of view 0's slice. "
               "`*` = no quiet round. n/a = the library refuses that tolerance.")
    for mode in ("batch", "single"):
        rows = [r for r in doc["results"] if r["mode"].startswith(mode)]
        if not rows:
            continue
        out.append("")
        out.append(f"**{rows[0]['mode']}**" + (": prepare (plan + points) not included, see JSON"
                                                if mode == "batch" else ": every call pays the full 3D FFT"))
        out.append("")
        out.append("| peer | prec | variant | " + " | ".join(f"tol {t:g}" for t in tols) + " |")
        out.append("|---|---|---|" + "---|" * len(tols))
        keys = []
        for r in rows:
            k = (r["peer"], r["precision"], r["variant"])
            if k not in keys:
                keys.append(k)
        for k in keys:
            cells = []
            for t in tols:
                r = next((r for r in rows if (r["peer"], r["precision"], r["variant"]) == k and r["tol"] == t), None)
                if r is None:
                    cells.append("")
                elif "error" in r:
                    cells.append("n/a")
                else:
                    cells.append(f"{r['ms_per_view']:.2f}{'*' if r.get('noisy') else ''} / {r['error_slice']:.1e}")
            out.append(f"| {k[0]} | {k[1]} | {k[2]} | " + " | ".join(cells) + " |")
    if doc.get("fft"):
        out.append("")
        out.append("| 3D FFT, 2 threads | size | median ms | min ms | plan ms |")
        out.append("|---|---|---|---|---|")
        for r in doc["fft"]:
            pm = r.get("plan_ms")
            out.append(f"| {r['peer']} {r['transform']}{' ' + r['flags'] if 'flags' in r else ''} | "
                       f"{'x'.join(map(str, r['size']))} | {r['ms']:.1f}{'*' if r.get('noisy') else ''} | "
                       f"{r['ms_min']:.1f} | {'' if pm is None else f'{pm:.0f}'} |")
    return "\n".join(out) + "\n"


# ==========================================================================
# Main
# ==========================================================================

def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=128, choices=[16, 32, 64, 128, 256], help="volume size N (cube)")
    ap.add_argument("--views", type=int, default=64, help="number of Fibonacci views")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", default=None, help="write results here")
    ap.add_argument("--volume", default=None, help="float .npy volume a[z][y][x] (cubic) instead of the blobs")
    ap.add_argument("--dump-dir", default=None,
                    help="write volume.npy, views.npy, frames.npy, ref_slice0.npy, inputs.json")
    ap.add_argument("--dump-only", action="store_true", help="write the dump and exit")
    ap.add_argument("--tols", default=DEFAULT_TOLS, help=f"comma list (default {DEFAULT_TOLS})")
    ap.add_argument("--precisions", default="single,double")
    ap.add_argument("--peers", default="finufft,ducc0,fftw")
    ap.add_argument("--modes", default="batch,single", help="batch: all views in one call; single: one view per call")
    ap.add_argument("--rounds", type=int, default=3, help="passes over all configurations (interleaved)")
    ap.add_argument("--reps", type=int, default=5, help="timed batch calls per round (after a warm-up)")
    ap.add_argument("--single-views", type=int, default=8, help="views timed per round in single mode")
    ap.add_argument("--single-reps", type=int, default=1, help="passes over those views per round")
    ap.add_argument("--finufft-upsampfac", default="2.0,default",
                    help="comma list of upsampfac values; 'default' = library default (0 = auto)")
    ap.add_argument("--finufft-fftw", default="estimate,measure",
                    help="FINUFFT opts.fftw: estimate (library default) and/or measure")
    ap.add_argument("--ducc-sigma", default="default,2", help="'default' = [1.19,2.51], '2' = [1.99,2.01]")
    ap.add_argument("--fft-reps", type=int, default=7, help="timed 3D FFTs per round")
    ap.add_argument("--fft-flags", default="FFTW_MEASURE")
    ap.add_argument("--quiet-threshold", type=float, default=0.3,
                    help="a round counts if other processes used at most this many cores meanwhile")
    ap.add_argument("--max-wait", type=float, default=20.0, help="seconds to wait for a quiet machine per block")
    ap.add_argument("--max-minutes", type=float, default=0.0,
                    help="start no new round after this many minutes (0 = no limit)")
    ap.add_argument("--brute-points", type=int, default=200)
    ap.add_argument("--markdown-from", default=None, metavar="JSON",
                    help="print markdown tables of an earlier run's JSON and exit")
    ap.add_argument("--skip-checks", action="store_true", help="skip the N=16/15 convention check")
    return ap.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    if args.markdown_from:
        with open(args.markdown_from) as f:
            print(markdown_tables(json.load(f)), end="")
        return 0
    tols = [float(t) for t in args.tols.split(",") if t]
    precs = [p for p in args.precisions.split(",") if p]
    peers = [p for p in args.peers.split(",") if p]
    modes = [m for m in args.modes.split(",") if m]
    for p in precs:
        if p not in PREC:
            sys.exit(f"unknown precision {p}")

    if args.volume:
        vol = np.load(args.volume)
        if vol.ndim != 3 or len(set(vol.shape)) != 1:
            sys.exit(f"--volume must be a cubic 3D array, got shape {vol.shape}")
        vol = np.ascontiguousarray(vol, dtype=np.float32)
        vol_desc = {"source": os.path.abspath(args.volume)}
    else:
        vol, blobs = make_volume(args.n)
        vol_desc = {"source": f"gaussian blobs, seed {VOLUME_SEED}, {N_BLOBS} blobs", "blobs": blobs}
    n = vol.shape[0]
    L = 2 * n
    views = fibonacci_views(args.views)
    frames = np.array([[v, *view_frame(v)] for v in views])  # (nv, 3, 3): V, right, up
    pts = slice_points(views, L)
    single_views = min(args.single_views, args.views)
    meter = CpuMeter()

    doc = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "machine": machine_info(), "versions": versions(), "git": git_rev(),
           "loadavg_start": list(os.getloadavg()),
           "config": {"n": n, "L": L, "views": args.views, "threads": args.threads, "rounds": args.rounds,
                      "reps": args.reps, "single_views": single_views, "single_reps": args.single_reps,
                      "tols": tols, "precisions": precs, "modes": modes,
                      "quiet_threshold_cores": args.quiet_threshold,
                      "image_step": "ducc0.fft.c2c inverse, inorm=2 (1/L^2), real part; slices and images in FFT order",
                      "volume": vol_desc, "volume_sum": float(vol.astype(np.float64).sum())},
           "results": [], "fft": []}

    if args.dump_dir:
        os.makedirs(args.dump_dir, exist_ok=True)
        np.save(os.path.join(args.dump_dir, "volume.npy"), vol)
        np.save(os.path.join(args.dump_dir, "views.npy"), views.astype(np.float64))
        np.save(os.path.join(args.dump_dir, "frames.npy"), frames.astype(np.float64))
        log(f"wrote volume.npy {vol.shape} float32, views.npy {views.shape}, frames.npy {frames.shape} "
            f"to {args.dump_dir}")

    if not args.skip_checks:
        log("convention check at N=16 and N=15 ...")
        doc["convention_check"] = convention_check(args.threads)
        log("  " + json.dumps(doc["convention_check"]))

    log(f"reference for view 0 (N={n}, L={L}) ...")
    ref_slice, doc["reference"] = make_reference(vol, pts[0], args.threads, args.brute_points)
    ref_img = reference_image(ref_slice, L)
    log("  " + json.dumps(doc["reference"]))
    if args.dump_dir:
        nat = np.fft.fftshift(ref_slice.reshape(L, L))  # natural order [b + L/2, a + L/2]
        np.save(os.path.join(args.dump_dir, "ref_slice0.npy"), nat)
        with open(os.path.join(args.dump_dir, "inputs.json"), "w") as f:
            json.dump({"n": n, "L": L, "views": args.views, "volume": vol_desc,
                       "views_formula": "i=0..n-1: z=1-(2i+1)/n, r=sqrt(1-z^2), phi=i*pi*(3-sqrt(5)), "
                                        "V=(r cos phi, r sin phi, z)",
                       "frame": "U=(0,1,0) unless |V_y|>0.99 then (0,0,1); right=normalize(V x U); up=right x V",
                       "frames_npy": "frames[i] = [V, right, up], each (x,y,z)",
                       "ref_slice0_npy": "view 0, complex128, index [b+L/2, a+L/2], k=(a right+b up)/L, "
                                         + doc["reference"]["source"]}, f, indent=1)
    if args.dump_only:
        return 0

    fftb = None
    if "fftw" in peers:
        log(f"3D FFT {L}^3: planning ...")
        fftb = FftBench(vol, L, args.threads, args.fft_flags)

    ctxs = {}
    for prec in precs:
        log(f"preparing inputs ({prec}) ...")
        ctxs[prec] = Ctx(vol, pts, L, args.threads, prec, ref_slice, ref_img, meter)
        doc["config"][f"complex_copy_ms_{prec}"] = ctxs[prec].grid_ms
        doc["config"][f"phase_precompute_ms_{prec}"] = ctxs[prec].phase_ms

    fin_ups = [None if u == "default" else float(u) for u in args.finufft_upsampfac.split(",") if u]
    fin_fftw = [f for f in args.finufft_fftw.split(",") if f]
    ducc_vars = [v for v in args.ducc_sigma.split(",") if v]
    jobs = []  # (key, fn)
    for prec in precs:
        ctx = ctxs[prec]
        for tol in tols:
            for mode in modes:
                mdesc = f"batch ({args.views} views per call)" if mode == "batch" else "single (1 view per call)"
                reps = args.reps if mode == "batch" else args.single_reps
                if "ducc0" in peers and ducc0 is not None:
                    for var in ducc_vars:
                        key = {"peer": "ducc0", "mode": mdesc, "precision": prec, "tol": tol,
                               "variant": "sigma=default[1.19,2.51]" if var == "default" else "sigma=2 [1.99,2.01]",
                               "api": "nufft.plan(all views)+plan.u2nu" if mode == "batch" else "nufft.u2nu per view",
                               "threads": args.threads}
                        jobs.append((key, lambda ctx=ctx, mode=mode, tol=tol, var=var, reps=reps:
                                     run_ducc(ctx, mode, tol, var, reps, single_views)))
                if "finufft" in peers and finufft is not None:
                    for ups in fin_ups:
                        for fw in fin_fftw:
                            key = {"peer": "finufft", "mode": mdesc, "precision": prec, "tol": tol,
                                   "variant": (f"upsampfac={ups}" if ups is not None else "upsampfac=auto")
                                   + f" fftw={fw}",
                                   "api": "Plan(2).setpts(all views)+execute" if mode == "batch"
                                   else "Plan(2); per view setpts+execute",
                                   "threads": args.threads}
                            jobs.append((key, lambda ctx=ctx, mode=mode, tol=tol, ups=ups, fw=fw, reps=reps:
                                         run_finufft(ctx, mode, tol, ups, fw, reps, single_views)))

    blocks = [[] for _ in jobs]
    failed = [None] * len(jobs)
    waited_total = 0.0
    t_start = time.perf_counter()
    for rnd in range(args.rounds):
        if rnd > 0 and args.max_minutes and (time.perf_counter() - t_start) / 60 > args.max_minutes:
            log(f"time budget of {args.max_minutes} min used up: stopping after {rnd} rounds")
            break
        log(f"=== round {rnd + 1}/{args.rounds} ===")
        if fftb is not None:
            fftb.run_round(meter, args.fft_reps, args.quiet_threshold, args.max_wait)
        for j, (key, fn) in enumerate(jobs):
            if failed[j] is not None:
                continue
            waited, _ = meter.wait_quiet(args.quiet_threshold, args.max_wait)
            waited_total += waited
            tag = f"  {key['peer']:7} {key['mode'].split()[0]:6} {key['precision']:6} tol={key['tol']:g} {key['variant']}"
            try:
                b = fn()
            except Exception as e:
                lines = [s for s in str(e).strip().splitlines() if s.strip()]
                msg = next((s for s in lines if "No appropriate kernel" in s or "must be" in s),
                           lines[-1] if lines else repr(e))
                failed[j] = msg[:200]
                log(f"{tag}: n/a: {failed[j]}")
                continue
            blocks[j].append(b)
            s = b["samples"]["total"]
            log(f"{tag}: {1e3 * med(s):.2f} ms/view (foreign {b['foreign']:.2f} cores), "
                f"prepare {b['prepare_ms']:.0f} ms, err {b['error_slice']:.2e} / {b['error_image']:.2e}")
        finish(doc, jobs, blocks, failed, fftb, args, waited_total, rnd + 1)  # checkpoint each round
    print_tables(doc)
    if args.json:
        log(f"wrote {args.json}")
    return 0


def finish(doc, jobs, blocks, failed, fftb, args, waited_total, rounds_done):
    doc["results"] = []
    for (key, _), bl, fail in zip(jobs, blocks, failed):
        if bl:
            doc["results"].append(aggregate(key, bl, args.quiet_threshold))
        else:
            doc["results"].append({**key, "error": fail or "not run"})
    if fftb is not None:
        doc["fft"] = fftb.rows(args.quiet_threshold)
    doc["rounds_done"] = rounds_done
    doc["waited_for_quiet_s"] = waited_total
    doc["loadavg_end"] = list(os.getloadavg())
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
        os.replace(tmp, args.json)


if __name__ == "__main__":
    sys.exit(main())
