#!/usr/bin/env python3
"""H-infinity oracle campaign: seeded random plants, suspmu hinfsyn against a certified
SLICOT bisection (SB10AD JOB=4 per gamma, accepted only if AB13DD measures a stable closed
loop with norm <= gamma (1 + 1e-5)).

usage: hinf_campaign.py SUSPMU_BINARY [--count N] [--seed S] [--sizes 4,8,...] [--keep DIR]
Prints one line per plant and a summary; exit 1 on any failure (seed printed to replay).
"""
import argparse, json, os, subprocess, sys, tempfile, time
import numpy as np
import slycot

TOL_ABOVE = 1e-3      # suspmu's gamma may exceed the certified optimum by at most 0.1 %
CERT = 1e-5           # AB13DD closed-loop norm allowance of the certified bisection
RTOL = 1e-6           # bisection tolerance of the reference

def plant(seed, n, d11, d22, scale=False):
    rng = np.random.default_rng(seed)
    nw = int(rng.integers(1, 5)); nu = int(rng.integers(1, 5))
    nz = int(rng.integers(nu, nu + 4)); ny = int(rng.integers(1, nw + 1))
    square = rng.random() < 0.2
    if square:
        nz, nw = nu, ny
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    t = np.triu(rng.standard_normal((n, n)), 1) * 0.5
    eig = -np.abs(rng.standard_normal(n)) - 0.1
    eig[: min(2, n)] = np.abs(eig[: min(2, n)])            # two unstable modes
    t[np.diag_indices(n)] = eig
    a = q @ t @ q.T
    b1 = rng.standard_normal((n, nw)); b2 = rng.standard_normal((n, nu))
    c1 = rng.standard_normal((nz, n)); c2 = rng.standard_normal((ny, n))
    d12 = rng.standard_normal((nz, nu)); d21 = rng.standard_normal((ny, nw))
    d11 = rng.standard_normal((nz, nw)) if d11 else np.zeros((nz, nw))
    d22 = rng.standard_normal((ny, nu)) if d22 else np.zeros((ny, nu))
    b = np.hstack([b1, b2]); c = np.vstack([c1, c2])
    d = np.block([[d11, d12], [d21, d22]])
    if scale:
        s = 10.0 ** rng.uniform(-3, 3, n)
        a = a * s[:, None] / s[None, :]; b = b * s[:, None]; c = c / s[None, :]
    return a, b, c, d, ny, nu

def closed_norm(a, b, c, d, ny, nu, k):
    ak, bk, ck, dk = k
    n, m = b.shape; p = c.shape[0]
    b1, b2 = b[:, : m - nu], b[:, m - nu :]
    c1, c2 = c[: p - ny], c[p - ny :]
    d11, d12 = d[: p - ny, : m - nu], d[: p - ny, m - nu :]
    d21, d22 = d[p - ny :, : m - nu], d[p - ny :, m - nu :]
    e = np.linalg.inv(np.eye(ny) - d22 @ dk)          # (I - D22 Dk)^-1
    f = np.linalg.inv(np.eye(nu) - dk @ d22)
    nk = ak.shape[0]
    acl = np.block([[a + b2 @ f @ dk @ c2, b2 @ f @ ck], [bk @ e @ c2, ak + bk @ e @ d22 @ ck]])
    bcl = np.vstack([b1 + b2 @ f @ dk @ d21, bk @ e @ d21])
    ccl = np.hstack([c1 + d12 @ f @ dk @ c2, d12 @ f @ ck])
    dcl = d11 + d12 @ f @ dk @ d21
    if np.max(np.linalg.eigvals(acl).real) >= 0:
        return np.inf
    nn = acl.shape[0]
    g, _ = slycot.ab13dd("C", "I", "S", "D", nn, bcl.shape[1], ccl.shape[0], acl, np.eye(nn), bcl, ccl, dcl)
    return g

def slicot_feasible(a, b, c, d, ny, nu, gamma):
    n, m = b.shape; p = c.shape[0]
    try:
        out = slycot.sb10ad(n, m, p, nu, ny, gamma, a, b, c, d, job=4)
    except Exception:
        return False, None
    k = out[1:5]
    g = closed_norm(a, b, c, d, ny, nu, k)
    return g <= gamma * (1 + CERT), g

def slicot_optimum(a, b, c, d, ny, nu, hi):
    """Smallest certified gamma (an upper bound on gamma_opt) by bisection below `hi`."""
    lo = 0.0
    ok, _ = slicot_feasible(a, b, c, d, ny, nu, hi)
    while not ok:
        hi *= 2
        if hi > 1e12:
            return None
        ok, _ = slicot_feasible(a, b, c, d, ny, nu, hi)
    best = hi
    lo = hi / 1e3
    while best - lo > RTOL * best:
        mid = np.sqrt(lo * best) if best / lo > 2 else 0.5 * (lo + best)
        ok, _ = slicot_feasible(a, b, c, d, ny, nu, mid)
        if ok:
            best = mid
        else:
            lo = mid
    return best

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary"); ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1); ap.add_argument("--sizes", default="4,8,16,24,32,48,64,96,128")
    ap.add_argument("--keep", default=None)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    tmp = args.keep or tempfile.mkdtemp()
    os.makedirs(tmp, exist_ok=True)
    fails = 0
    for i in range(args.count):
        seed = args.seed * 100000 + i
        rng = np.random.default_rng(seed)
        n = sizes[i % len(sizes)]
        d11, d22 = bool(rng.random() < 0.5), bool(rng.random() < 0.5)
        scale = bool(rng.random() < 0.15)
        a, b, c, d, ny, nu = plant(seed, n, d11, d22, scale)
        path = os.path.join(tmp, f"plant_{seed}.json")
        json.dump({"a": a.tolist(), "b": b.tolist(), "c": c.tolist(), "d": d.tolist(), "n_meas": ny, "n_ctrl": nu}, open(path, "w"))
        t0 = time.perf_counter()
        r = subprocess.run([args.binary, "hinfsyn", path], capture_output=True, text=True)
        ts = time.perf_counter() - t0
        if r.returncode != 0:
            print(f"seed {seed} n={n} d11={d11} d22={d22} scale={scale}: suspmu exit {r.returncode}: {r.stderr.strip()[:200]}")
            fails += 1
            continue
        rep = json.loads(r.stdout)
        g = rep["gamma"]; glow = rep.get("gamma_low"); cln = rep["closed_loop_hinf_norm"]
        ref = slicot_optimum(a, b, c, d, ny, nu, max(cln, g) * 1.01)
        bad = []
        if glow is not None and cln < glow * (1 - 1e-9):
            bad.append(f"contradiction: closed-loop norm {cln:.6g} below gamma_low {glow:.6g}")
        if ref is not None and g > ref * (1 + TOL_ABOVE):
            bad.append(f"gamma {g:.6g} above certified optimum {ref:.6g} by {100*(g/ref-1):.3f} %")
        status = "FAIL " + "; ".join(bad) if bad else "ok"
        if bad:
            fails += 1
        print(f"seed {seed} n={n:3d} d11={int(d11)} d22={int(d22)} scale={int(scale)}: gamma {g:.6g} ref {ref if ref is None else f'{ref:.6g}'} K-norm {cln:.6g} ({ts:.2f} s) {status}", flush=True)
    print(f"{args.count - fails} passed, {fails} failed")
    sys.exit(1 if fails else 0)

if __name__ == "__main__":
    main()
