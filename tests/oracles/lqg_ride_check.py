#!/usr/bin/env python3
"""Independent check that a controller is the H2-optimal one for a generalized plant (the
ride-cost plant of suspmu's `[lqg] cost = "ride"`), from the exported JSON systems.

The plant P (inputs [w, u], outputs [z, y], last N_CTRL inputs u, last N_MEAS outputs y,
D11 = 0, D22 = 0) is state-balanced first (scipy.linalg.matrix_balance, an exact
powers-of-two similarity), then:

* the optimal cost from SciPy's CARE solver (each solution checked by its residual and
  its closed loop, see care()), without normalizing D12 and D21
  (Zhou, Doyle & Glover 1996, ch. 14):
      X: A'X + XA - (XB2 + C1'D12) R^-1 (B2'X + D12'C1) + C1'C1 = 0,   R = D12'D12,
      Y: AY + YA' - (YC2' + B1D21') S^-1 (C2Y + D21B1') + B1B1' = 0,   S = D21D21',
      F = -R^-1 (B2'X + D12'C1),
      J_opt^2 = trace(B1'XB1) + trace(R F Y F');
* the closed-loop H2 norm of the exported controller K (u = K y) from the controllability
  and the observability Gramians of the balanced closed loop (SciPy Lyapunov solver);
* if slycot is installed, SB10HD's H2 controller (python-control `h2syn`) on the balanced
  plant and its closed-loop H2 norm.

usage: lqg_ride_check.py PLANT.json CONTROLLER.json N_MEAS N_CTRL
Prints one JSON object: {"optimal", "closed_loop", "closed_loop_obs", "stable",
"sb10hd"} ("sb10hd" is null without slycot).
"""
import json, sys
import numpy as np
import scipy.linalg as sl


def load(path):
    d = json.load(open(path))
    n = len(d["a"])
    mats = []
    for k in "abcd":
        m = np.array(d[k], dtype=float)
        mats.append(m.reshape(len(d[k]), -1) if m.size else m.reshape(len(d[k]), 0))
    a, b, c, dd = mats
    if n == 0:
        a = np.zeros((0, 0))
    return a, b, c, dd


def closed_loop(p, k, nm, nc):
    a, b, c, d = p
    ak, bk, ck, dk = k
    b1, b2 = b[:, :-nc], b[:, -nc:]
    c1, c2 = c[:-nm, :], c[-nm:, :]
    d12, d21 = d[:-nm, -nc:], d[-nm:, :-nc]
    acl = np.block([[a + b2 @ dk @ c2, b2 @ ck], [bk @ c2, ak]])
    bcl = np.vstack([b1 + b2 @ dk @ d21, bk @ d21])
    ccl = np.hstack([c[:-nm, :] + d12 @ dk @ c2, d12 @ ck])
    return acl, bcl, ccl


def balanced(a, b, c):
    _, (s, _) = sl.matrix_balance(a, permute=False, separate=True)
    return a * (1 / s)[:, None] * s[None, :], b / s[:, None], c * s[None, :]


def h2(acl, bcl, ccl):
    acl, bcl, ccl = balanced(acl, bcl, ccl)
    wc = sl.solve_continuous_lyapunov(acl, -bcl @ bcl.T)
    wo = sl.solve_continuous_lyapunov(acl.T, -ccl.T @ ccl)
    return float(np.sqrt(np.trace(ccl @ wc @ ccl.T))), float(np.sqrt(np.trace(bcl.T @ wo @ bcl)))


def care(a, b, q, r, s):
    """Stabilizing solution of A'X + XA - (XB + S) R^-1 (B'X + S') + Q = 0 by SciPy, with its
    own balancing first and without it when that fails (the generalized Schur reordering
    of the balanced pencil can refuse a swap on these plants, whose states span many
    decades, depending on the last bits of the data). Either way the solution is accepted
    only with a relative residual below 1e-8 and a stable closed loop A - B R^-1 (B'X + S')."""
    err = None
    for bal in (True, False):
        try:
            x = sl.solve_continuous_are(a, b, q, r, s=s, balanced=bal)
        except (ValueError, np.linalg.LinAlgError) as e:
            err = e
            continue
        g = np.linalg.solve(r, b.T @ x + s.T)
        res = a.T @ x + x @ a - (x @ b + s) @ g + q
        scale = 2 * np.linalg.norm(a) * np.linalg.norm(x) + np.linalg.norm(q) \
            + np.linalg.norm((x @ b + s) @ g)
        stable = np.linalg.eigvals(a - b @ g).real.max() < 0
        if np.linalg.norm(res) <= 1e-8 * scale and stable:
            return x
        err = ValueError(f"CARE solution (balanced={bal}) fails its residual/stability check")
    raise SystemExit(f"no certified CARE solution: {err}")


def main():
    plant_path, k_path, nm, nc = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    a, b, c, d = load(plant_path)
    k = load(k_path)
    if np.abs(d[:-nm, :-nc]).max(initial=0.0) > 0 or np.abs(d[-nm:, -nc:]).max(initial=0.0) > 0:
        raise SystemExit("expected D11 = 0 and D22 = 0")
    a, b, c = balanced(a, b, c)
    b1, b2 = b[:, :-nc], b[:, -nc:]
    c1, c2 = c[:-nm, :], c[-nm:, :]
    d12, d21 = d[:-nm, -nc:], d[-nm:, :-nc]
    r = d12.T @ d12
    s = d21 @ d21.T
    x = care(a, b2, c1.T @ c1, r, c1.T @ d12)
    y = care(a.T, c2.T, b1 @ b1.T, s, b1 @ d21.T)
    f = -np.linalg.solve(r, b2.T @ x + d12.T @ c1)
    optimal = float(np.sqrt(np.trace(b1.T @ x @ b1) + np.trace(r @ f @ y @ f.T)))
    # The exported controller on the (unbalanced) plant: the loop is balanced in h2().
    p = load(plant_path)
    acl, bcl, ccl = closed_loop(p, k, nm, nc)
    stable = bool(np.linalg.eigvals(acl).real.max() < 0)
    cl, cl_obs = h2(acl, bcl, ccl)
    sb10hd = None
    try:
        import control
        import slycot  # noqa: F401

        kk = control.h2syn(control.ss(a, b, c, d), nm, nc)
        pb = (a, b, c, d)
        acl2, bcl2, ccl2 = closed_loop(pb, (kk.A, kk.B, kk.C, kk.D), nm, nc)
        sb10hd = h2(acl2, bcl2, ccl2)[0]
    except ImportError:
        pass
    print(json.dumps({
        "optimal": optimal,
        "closed_loop": cl,
        "closed_loop_obs": cl_obs,
        "stable": stable,
        "sb10hd": sb10hd,
    }))


if __name__ == "__main__":
    main()
