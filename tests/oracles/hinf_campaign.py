#!/usr/bin/env python3
"""H-infinity oracle campaign: seeded random plants, suspmu hinfsyn against SLICOT through
slycot. A SLICOT gamma counts only when *certified*: SB10AD (JOB=4) returns a controller and
AB13DD measures a stable closed loop with norm <= gamma (1 + 1e-5); SB10AD's success flag
alone is never trusted.

Checks on every plant (a failure prints the seed and the plant's variant to replay it):
  * contradiction: suspmu's closed-loop norm below its own proven gamma_low, or a certified
    SLICOT controller below gamma_low (the proof would be wrong);
  * accuracy: a certified SLICOT controller at gamma / (1 + 1e-3), i.e. suspmu's gamma more
    than 0.1 % above an achievable level;
  * contract: the closed-loop norm at most (1 + backoff) gamma;
  * measurement: AB13DD on the closed loop with the exported controller agrees with the
    printed closed-loop norm, and never exceeds a printed closed_loop_hinf_norm_upper (both
    to 1e-6 relative plus ten times AB13DD's spread on closed loops whose plant and
    controller entries are perturbed by 4 ulps: near-optimal closed loops can be that
    sensitive to their realization). A closed loop that AB13DD finds unstable, or that
    such a perturbation makes unstable (marginally stable, the spread infinite), fails:
    there is nothing to agree with.

--mode full (default) finds the certified optimum by bisection (relative 1e-5) and reports
it; --mode quick (CI) tests only the two decisive levels, gamma_low (1 - 1e-4) and
gamma / (1 + 1e-3), two certified SB10AD calls per plant.

usage: hinf_campaign.py SUSPMU_BINARY [--count N] [--seed S] [--sizes 4,8,...]
                        [--mode full|quick] [--traps K] [--backoff F] [--keep DIR]
Prints one line per plant and a summary; exit 1 on any failure.
"""
import argparse, json, os, subprocess, sys, tempfile, time
import numpy as np
import slycot

TOL_ABOVE = 1e-3      # suspmu's gamma may exceed the certified optimum by at most 0.1 %
CERT = 1e-5           # AB13DD closed-loop norm allowance of a certified SLICOT gamma
RTOL = 1e-5           # bisection tolerance of the reference optimum (full mode)
BRACKET = 2e-3        # full mode: first bracket gamma / (1 + BRACKET), gamma (1 + BRACKET)
LOW_PROBE = 1e-4      # quick mode: SLICOT is asked for a controller at gamma_low (1 - LOW_PROBE)
CONTRACT_SLACK = 1e-6 # relative slack of the closed-loop norm against (1 + backoff) gamma_low
NORM_AGREE = 1e-6     # relative agreement of the printed closed-loop norm with AB13DD's
SPREAD_FACTOR = 10.0  # ... plus this many times AB13DD's own spread under ulp perturbations
TRAPS = ("near_singular_d12", "light_damping", "near_jw_zero", "hidden_slow_mode")


def plant(seed, n, d11, d22, scale=False, trap=None):
    """The reference family: A = Q T Q^T with two unstable modes (T upper triangular), dense B and C, random
    full-rank D12/D21 (non-square channels, 20 % square), optional D11, D22 and a state
    scaling by 10^[-3, 3]. A trap makes the optimum numerically hard: D12 with a singular
    value 1e-4 (`near_singular_d12`), a mode pair with damping 1e-4 (`light_damping`), a
    plant whose P12 has a zero 1e-4 from the imaginary axis (`near_jw_zero`), or one more
    state at s = -1e-4 hidden from every output (`hidden_slow_mode`) or seen through 1e-9
    (`weak_slow_mode`, only with --trap)."""
    rng = np.random.default_rng(seed)
    nw = int(rng.integers(1, 5)); nu = int(rng.integers(1, 5))
    nz = int(rng.integers(nu, nu + 4)); ny = int(rng.integers(1, nw + 1))
    square = rng.random() < 0.2
    if square:
        nz, nw = nu, ny
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    # Strictly upper part of T scaled by 0.5 sqrt(16 / n) beyond 16 states: the departure
    # from normality of a random triangular matrix with O(1) entries makes its resolvent
    # grow exponentially with n (Trefethen & Viswanath, SIAM J. Matrix Anal. Appl. 19, 1998),
    # and with a fixed 0.5 the 64-128-state plants have optima beyond 1e8 that no solver,
    # SLICOT included, certifies; up to 16 states the family is unchanged.
    t = np.triu(rng.standard_normal((n, n)), 1) * 0.5 * np.sqrt(16.0 / max(n, 16))
    eig = -np.abs(rng.standard_normal(n)) - 0.1
    eig[: min(2, n)] = np.abs(eig[: min(2, n)])            # two unstable modes
    t[np.diag_indices(n)] = eig
    if trap == "light_damping" and n >= 4:
        w0 = 1.0 + 9.0 * rng.random()
        t[2:4, 2:4] = [[-1e-4 * w0, w0], [-w0, -1e-4 * w0]]
        t[2:4, :2] = 0.0
    a = q @ t @ q.T
    b1 = rng.standard_normal((n, nw)); b2 = rng.standard_normal((n, nu))
    c1 = rng.standard_normal((nz, n)); c2 = rng.standard_normal((ny, n))
    d12 = rng.standard_normal((nz, nu)); d21 = rng.standard_normal((ny, nw))
    d11 = rng.standard_normal((nz, nw)) if d11 else np.zeros((nz, nw))
    d22 = rng.standard_normal((ny, nu)) if d22 else np.zeros((ny, nu))
    if trap == "near_singular_d12":
        u, s, vt = np.linalg.svd(d12, full_matrices=False)
        s[-1] = 1e-4 * s[0]
        d12 = (u * s) @ vt
    if trap == "near_jw_zero":
        # P12 gets a zero at z = -1e-4 + j w0: with v = (A - z I)^-1 B2 e1, every row of C1
        # is set to the least-norm real solution of C1 v = D12 e1, so that
        # [A - z I, B2; C1, D12] [-v; e1] = 0.
        w0 = 1.0 + rng.random()
        v = np.linalg.solve(a - complex(-1e-4, w0) * np.eye(n), b2[:, 0])
        m = np.vstack([v.real, v.imag])
        for i in range(nz):
            c1[i] = np.linalg.lstsq(m, np.array([d12[i, 0], 0.0]), rcond=None)[0]
    if trap in ("hidden_slow_mode", "weak_slow_mode"):
        # One more state x_h' = -1e-4 x_h + r x + g w, driven by the states and strongly by
        # the disturbances, seen by no output (hidden_slow_mode; its Hamiltonian pair near
        # the origin is nearly defective) or by the outputs through 1e-9 (weak_slow_mode),
        # mixed into all states by a random orthogonal similarity.
        a = np.block([[a, np.zeros((n, 1))], [rng.standard_normal((1, n)), np.array([[-1e-4]])]])
        b1 = np.vstack([b1, 3.0 * rng.standard_normal((1, nw))]); b2 = np.vstack([b2, np.zeros((1, nu))])
        weak = 1e-9 if trap == "weak_slow_mode" else 0.0
        c1 = np.hstack([c1, weak * rng.standard_normal((nz, 1))]); c2 = np.hstack([c2, weak * rng.standard_normal((ny, 1))])
        qh, _ = np.linalg.qr(rng.standard_normal((n + 1, n + 1)))
        a = qh.T @ a @ qh; b1 = qh.T @ b1; b2 = qh.T @ b2; c1 = c1 @ qh; c2 = c2 @ qh
        n += 1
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
    acl = np.block([[a + b2 @ f @ dk @ c2, b2 @ f @ ck], [bk @ e @ c2, ak + bk @ e @ d22 @ ck]])
    bcl = np.vstack([b1 + b2 @ f @ dk @ d21, bk @ e @ d21])
    ccl = np.hstack([c1 + d12 @ f @ dk @ c2, d12 @ f @ ck])
    dcl = d11 + d12 @ f @ dk @ d21
    if np.max(np.linalg.eigvals(acl).real) >= 0:
        return np.inf
    nn = acl.shape[0]
    g, _ = slycot.ab13dd("C", "I", "S", "D", nn, bcl.shape[1], ccl.shape[0], acl, np.eye(nn), bcl, ccl, dcl)
    return g


def rounding_spread(a, b, c, d, ny, nu, k, ab, seed):
    """Largest change of AB13DD's closed-loop norm when every entry of plant and controller
    is multiplied by 1 + 4 eps u, u uniform in [-1, 1] (two draws)."""
    rng = np.random.default_rng(seed ^ 0x5eed)
    eps = np.finfo(float).eps
    bump = lambda m: m * (1 + 4 * eps * rng.uniform(-1, 1, m.shape))
    worst = 0.0
    for _ in range(2):
        g = closed_norm(bump(a), bump(b), bump(c), bump(d), ny, nu, tuple(bump(x) for x in k))
        worst = max(worst, abs(g - ab))
    return worst


def slicot_feasible(a, b, c, d, ny, nu, gamma):
    """Whether SB10AD (JOB=4) gives a controller whose measured norm is <= gamma (1 + CERT)."""
    n, m = b.shape; p = c.shape[0]
    try:
        out = slycot.sb10ad(n, m, p, nu, ny, gamma, a, b, c, d, job=4)
    except Exception:
        return False
    return closed_norm(a, b, c, d, ny, nu, out[1:5]) <= gamma * (1 + CERT)


def slicot_optimum(a, b, c, d, ny, nu, g):
    """Smallest certified gamma (an upper bound on gamma_opt) by bisection, bracketed
    around suspmu's gamma `g` (widened geometrically as needed); None if no certified
    controller up to 1e12."""
    hi = g * (1 + BRACKET)
    while not slicot_feasible(a, b, c, d, ny, nu, hi):
        hi *= 2
        if hi > 1e12:
            return None
    lo = g / (1 + BRACKET)
    while slicot_feasible(a, b, c, d, ny, nu, lo):
        hi, lo = lo, lo / 4
        if lo < 1e-12:
            return hi
    while hi - lo > RTOL * hi:
        mid = np.sqrt(lo * hi)
        if slicot_feasible(a, b, c, d, ny, nu, mid):
            hi = mid
        else:
            lo = mid
    return hi


def variant(seed, n, traps):
    rng = np.random.default_rng(seed)
    d11, d22 = bool(rng.random() < 0.5), bool(rng.random() < 0.5)
    scale = bool(rng.random() < 0.15)
    trap = TRAPS[int(rng.integers(len(TRAPS)))] if traps else None
    return d11, d22, scale, trap


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary"); ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sizes", default="4,8,16,24,32,48,64,96,128")
    ap.add_argument("--mode", choices=["full", "quick"], default="full")
    ap.add_argument("--traps", type=int, default=0, help="the last K plants are conditioning traps")
    ap.add_argument("--trap", default=None, help="make every trap plant this one (default: drawn from TRAPS)")
    ap.add_argument("--backoff", type=float, default=1e-3)
    ap.add_argument("--keep", default=None)
    ap.add_argument("--start", type=int, default=0, help="resume a campaign at plant index START")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    tmp = args.keep or tempfile.mkdtemp()
    os.makedirs(tmp, exist_ok=True)
    fails = 0; worst = 0.0; t_ours = 0.0; t_ref = 0.0; proven = 0
    for i in range(args.start, args.count):
        seed = args.seed * 100000 + i
        n = sizes[i % len(sizes)]
        d11, d22, scale, trap = variant(seed, n, i >= args.count - args.traps)
        if trap and args.trap:
            trap = args.trap
        a, b, c, d, ny, nu = plant(seed, n, d11, d22, scale, trap)
        tag = f"seed {seed} n={n:3d} d11={int(d11)} d22={int(d22)} scale={int(scale)}" + (f" trap={trap}" if trap else "")
        path = os.path.join(tmp, f"plant_{seed}.json")
        json.dump({"a": a.tolist(), "b": b.tolist(), "c": c.tolist(), "d": d.tolist(), "n_meas": ny, "n_ctrl": nu}, open(path, "w"))
        t0 = time.perf_counter()
        r = subprocess.run([args.binary, "hinfsyn", path, "--backoff", repr(args.backoff)], capture_output=True, text=True)
        ts = time.perf_counter() - t0; t_ours += ts
        if r.returncode != 0:
            msg = r.stderr.strip()[:200]
            # A violated assumption that SLICOT confirms (no certified controller at all) is
            # a correct answer on a trap; anything else is a failure.
            if trap and r.returncode == 3 and slicot_optimum(a, b, c, d, ny, nu, 1.0) is None:
                print(f"{tag}: suspmu exit 3 ({msg[:80]}), SLICOT finds no controller either: ok", flush=True)
                continue
            print(f"{tag}: FAIL suspmu exit {r.returncode}: {msg}", flush=True)
            fails += 1
            continue
        rep = json.loads(r.stdout)
        g = rep["gamma"]; glow = rep["gamma_low"]; cln = rep["closed_loop_hinf_norm"]
        backoff = rep["backoff"]
        bad = []
        if cln < glow * (1 - 1e-9):
            bad.append(f"contradiction: closed-loop norm {cln:.6g} below gamma_low {glow:.6g}")
        # The back-off contract: built at (1 + F) gamma with the requested F, or with an
        # enlarged F_k when that controller failed its check (noted, not a failure).
        # A removal of hidden modes lets the norm exceed that by its response change.
        bound = g * (1 + backoff) + rep.get("hidden_response_error", 0.0) / (1 + CONTRACT_SLACK)
        if rep.get("hidden_modes", 0):
            tag += f" hidden modes removed {rep['hidden_modes']}"
        if backoff != args.backoff:
            tag += f" backoff enlarged to {backoff:g}"
        if cln > bound * (1 + CONTRACT_SLACK):
            bad.append(f"contract: closed-loop norm {cln:.7g} above {bound:.7g}")
        # The returned controller's closed loop measured by AB13DD: the printed norm must
        # agree, and a proven upper bound must not lie below it.
        kj = rep["controller"]; nk = kj["order"]
        k = tuple(np.array(kj[x], dtype=float).reshape(r, q) for x, r, q in
                  (("a", nk, nk), ("b", nk, ny), ("c", nu, nk), ("d", nu, ny)))
        ab = closed_norm(a, b, c, d, ny, nu, k)
        # Near-optimal controllers can make the closed loop's response sensitive to the
        # last bits of its realization (two closed-loop formulas then differ by far more
        # than AB13DD's accuracy): the rounding spread is measured by AB13DD on closed
        # loops of plant and controller perturbed by a few ulps.
        spread = rounding_spread(a, b, c, d, ny, nu, k, ab, seed)
        if not np.isfinite(ab):
            bad.append("AB13DD: the exported controller does not stabilise the plant")
        elif not np.isfinite(spread):
            # A closed loop that a few ulps make unstable is marginally stable: no
            # agreement to check, and not a pass.
            bad.append(f"closed loop marginally stable: a 4-ulp perturbation of plant and controller makes it unstable (AB13DD {ab:.9g})")
        elif not abs(ab - cln) <= NORM_AGREE * ab + SPREAD_FACTOR * spread:
            bad.append(f"closed-loop norm {cln:.9g} vs AB13DD {ab:.9g} (rounding spread {spread:.2g})")
        upper = rep.get("closed_loop_hinf_norm_upper")
        if upper is not None:
            proven += 1
            if np.isfinite(spread) and ab > upper * (1 + 1e-9) + SPREAD_FACTOR * spread:
                bad.append(f"proven upper bound {upper:.9g} below AB13DD's {ab:.9g} (rounding spread {spread:.2g})")
        t1 = time.perf_counter()
        if args.mode == "full":
            ref = slicot_optimum(a, b, c, d, ny, nu, g)
            refs = "none" if ref is None else f"{ref:.7g}"
            if ref is not None:
                worst = max(worst, g / ref - 1)
                if g > ref * (1 + TOL_ABOVE):
                    bad.append(f"gamma {g:.7g} above certified optimum {ref:.7g} by {100*(g/ref-1):.3f} %")
                if ref < glow * (1 - 1e-5):
                    bad.append(f"contradiction: certified SLICOT gamma {ref:.7g} below gamma_low {glow:.7g}")
        else:
            refs = "quick"
            if slicot_feasible(a, b, c, d, ny, nu, g / (1 + TOL_ABOVE)):
                bad.append(f"SLICOT certifies gamma {g / (1 + TOL_ABOVE):.7g}: gamma {g:.7g} more than 0.1 % above it")
            if slicot_feasible(a, b, c, d, ny, nu, glow * (1 - LOW_PROBE)):
                bad.append(f"contradiction: SLICOT certifies {glow * (1 - LOW_PROBE):.7g} below gamma_low {glow:.7g}")
        t_ref += time.perf_counter() - t1
        status = "FAIL " + "; ".join(bad) if bad else "ok"
        if bad:
            fails += 1
        print(f"{tag}: gamma {g:.7g} [{glow:.7g}] ref {refs} K-norm {cln:.7g} (AB13DD {ab:.7g}, spread {spread / ab:.1e}) ({ts:.2f} s) {status}", flush=True)
    print(f"{args.count - args.start - fails} passed, {fails} failed (mode {args.mode}, seed {args.seed}, sizes {args.sizes}, traps {args.traps});"
          f" worst gamma above the certified optimum {100*worst:.4f} %; closed-loop norm proven on {proven}; suspmu {t_ours:.1f} s, oracle {t_ref:.1f} s")
    sys.exit(1 if fails else 0)


if __name__ == "__main__":
    main()
