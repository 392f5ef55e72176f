"""Independent recomputation of the spectral ride metrics of `suspmu simulate --road`.

Reads vehicle_flexible.json, controller_<design>.json and ride_summary.json from DIR and
recomputes, with NumPy only and the definitions of DESIGN.md §5 (not the crate's code),
every nominal-flexible RMS metric of every design:

    RMS_i^2 = integral over f in [0.011 v, 2.83 v] Hz of
              |W_i(j2 pi f)|^2 |h_if(j2 pi f) + h_ir(j2 pi f) exp(-j 2 pi f tau)|^2 S(f) df,

S(f) = G_d(n0) (f/(v n0))^(-w) / v, tau = wheelbase_delay, W_0 = W_k (ISO 2631-1 with the
ISO 8041 parameters), W_i = 1 otherwise; tyre loads divided by the static loads (DLC).
The closed loop is F_l(G, K) with u = K y (y the last n_meas outputs of G, u its last
n_ctrl inputs), evaluated as h = G11 + G12 K (I - G22 K)^-1 G21 by direct solves at each
frequency; the integral is the trapezoid rule on a dense log grid (in ln f) refined
near every lightly damped pole of the open-loop vehicle and the controller.

Prints one line per design and metric and exits 1 if any relative difference exceeds
TOL (default 0.01). Usage: python3 ride_check.py DIR [TOL]
"""
import json
import sys

import numpy as np

KEYS = ["heave_acc_wk_rms", "pitch_acc_rms", "sd_f_rms", "sd_r_rms",
        "dlc_f", "dlc_r", "force_f_rms", "force_r_rms"]


def wk(f):
    """ISO 2631-1 W_k magnitude at f [Hz] (ISO 8041 parameters)."""
    s = 2j * np.pi * f
    w = lambda x: 2 * np.pi * x
    q12 = 1 / np.sqrt(2)
    w1, w2, w3, w4, w5, w6 = w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35)
    hp = s**2 / (s**2 + s * w1 / q12 + w1**2)
    lp = w2**2 / (s**2 + s * w2 / q12 + w2**2)
    tr = (1 + s / w3) / (1 + s / (0.63 * w4) + (s / w4) ** 2)
    st = (1 + s / (0.91 * w5) + (s / w5) ** 2) / (1 + s / (0.91 * w6) + (s / w6) ** 2) * (w5 / w6) ** 2
    return np.abs(hp * lp * tr * st)


def load(path):
    j = json.load(open(path))
    m = lambda k: np.array(j[k], dtype=float).reshape(len(j[k]), -1) if j[k] else np.zeros((0, 0))
    return j, m("a"), m("b"), m("c"), m("d")


def response(a, b, c, d, s):
    n = a.shape[0]
    if n == 0:
        return d.astype(complex)
    return c @ np.linalg.solve(s * np.eye(n) - a, b) + d


def grid(lo, hi, poles):
    base = np.geomspace(lo, hi, 20000)
    extra = []
    for p in poles:
        fr = abs(p.imag) / (2 * np.pi)
        bw = abs(p.real) / (2 * np.pi)
        if lo < fr < hi and bw < 0.05 * fr:
            extra.append(fr + bw * np.linspace(-60, 60, 2401))
    f = np.concatenate([base] + extra) if extra else base
    f = np.unique(f[(f >= lo) & (f <= hi)])
    return f


def main():
    d = sys.argv[1]
    tol = float(sys.argv[2]) if len(sys.argv) > 2 else 0.01
    summary = json.load(open(f"{d}/ride_summary.json"))
    road = summary["road"]
    gd, w, v, n0, tau = road["gd_n0"], road["waviness"], road["speed"], road["n0"], road["wheelbase_delay"]
    lo, hi = road["band_cycles_per_m"][0] * v, road["band_cycles_per_m"][1] * v
    gj, ga, gb, gc, gd_ = load(f"{d}/vehicle_flexible.json")
    nm, nc = gj["n_meas"], gj["n_ctrl"]
    loads = [gj["static_load_f"], gj["static_load_r"]]
    assert gj["input_names"][:2] == ["w_f", "w_r"]
    bad = 0
    for name, rec in sorted(summary["designs"].items()):
        if name == "passive":
            k = None
            poles = np.linalg.eigvals(ga)
        else:
            kj, ka, kb, kc, kd = load(f"{d}/controller_{name}.json")
            assert kj["input_names"] == gj["output_names"][-nm:], (kj["input_names"], gj["output_names"])
            k = (ka, kb, kc, kd)
            n, m = ga.shape[0], ka.shape[0]
            # closed-loop poles for the grid refinement
            b2, c2, d22 = gb[:, -nc:], gc[-nm:, :], gd_[-nm:, -nc:]
            e = np.linalg.inv(np.eye(nm) - d22 @ kd) if m or kd.size else np.eye(nm)
            ekd = kd @ e if kd.size else np.zeros((nc, nm))
            acl = np.block([
                [ga + b2 @ ekd @ c2, b2 @ (kc + ekd @ d22 @ kc) if m else np.zeros((n, 0))],
                [kb @ e @ c2 if m else np.zeros((0, n)), ka + kb @ e @ d22 @ kc if m else np.zeros((0, 0))],
            ])
            poles = np.linalg.eigvals(acl)
            if np.max(poles.real) >= 0:
                print(f"{name}: closed loop unstable")
                bad += 1
                continue
        f = grid(lo, hi, poles)
        ms = np.zeros(8)
        vals = np.zeros((8, f.size))
        for i, fi in enumerate(f):
            s = 2j * np.pi * fi
            g = response(ga, gb, gc, gd_, s)
            if k is None:
                h = g[:8, :2]
            else:
                kk = response(*k, s)
                g11, g12, g21, g22 = g[:-nm, :-nc], g[:-nm, -nc:], g[-nm:, :-nc], g[-nm:, -nc:]
                h = g11 + g12 @ kk @ np.linalg.solve(np.eye(nm) - g22 @ kk, g21)
                h = h[:8, :2]
            y = h[:, 0] + h[:, 1] * np.exp(-1j * 2 * np.pi * fi * tau)
            vals[:, i] = np.abs(y) ** 2 * gd * (fi / (v * n0)) ** (-w) / v
        vals[0] *= wk(f) ** 2
        ms = np.trapezoid(vals, f, axis=1) if hasattr(np, "trapezoid") else np.trapz(vals, f, axis=1)
        rms = np.sqrt(ms)
        rms[4] /= loads[0]
        rms[5] /= loads[1]
        for i, key in enumerate(KEYS):
            got = rec["nominal_flexible"][key]
            ref = rms[i]
            err = abs(got - ref) / ref if ref > 0 else abs(got)
            flag = "ok" if err <= tol or (ref < 1e-9 and abs(got) < 1e-9) else "MISMATCH"
            if flag != "ok":
                bad += 1
            print(f"{name} {key}: summary {got:.6g} independent {ref:.6g} rel {err:.2e} {flag}")
    print(f"{bad} mismatch(es)")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
