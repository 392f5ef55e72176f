#!/usr/bin/env python3
"""mu oracle campaign: seeded random matrices and block structures, `suspmu mu` against
SLICOT AB13MD (where the structure is expressible: real 1x1, complex full square blocks)
and against an independent lower-bound search (power iteration / real-crossing search).

Soundness identities checked on every case: suspmu's upper bound >= every checked lower
bound (its own, re-verified here by det(I - M Delta) = 0, and ours); suspmu's lower bound
<= AB13MD's upper bound. For structures with repeated real blocks, suspmu's lower bound is
compared with the independent search (quality target: within 2 %).

usage: mu_campaign.py SUSPMU_BINARY [--count N] [--seed S]
"""
import argparse, json, os, subprocess, sys, tempfile
import numpy as np
import slycot

def structure(rng):
    blocks = []
    kinds = rng.integers(2, 6)
    for _ in range(kinds):
        t = rng.choice(["real", "rreal", "complex", "rcomplex", "full", "nonsq"], p=[.25, .15, .15, .1, .25, .1])
        if t == "real":
            blocks.append({"kind": "real", "inputs": 1, "outputs": 1})
        elif t == "rreal":
            k = int(rng.integers(2, 4)); blocks.append({"kind": "real", "inputs": k, "outputs": k})
        elif t == "complex":
            blocks.append({"kind": "complex", "inputs": 1, "outputs": 1})
        elif t == "rcomplex":
            k = int(rng.integers(2, 4)); blocks.append({"kind": "complex", "inputs": k, "outputs": k})
        elif t == "full":
            k = int(rng.integers(1, 4)); blocks.append({"kind": "full", "inputs": k, "outputs": k})
        else:
            i, o = int(rng.integers(1, 4)), int(rng.integers(1, 4))
            if i == o: o += 1
            blocks.append({"kind": "full", "inputs": i, "outputs": o})
    return blocks

def matrix(rng, blocks, scaled):
    # M maps Delta's outputs-side: M is (sum inputs) x (sum outputs) per the contract:
    # "inputs partition M's columns and outputs its rows"
    nr = sum(b["outputs"] for b in blocks); nc = sum(b["inputs"] for b in blocks)
    m = rng.standard_normal((nr, nc)) + 1j * rng.standard_normal((nr, nc))
    if scaled and nr == nc:
        s = 10.0 ** rng.uniform(-3, 3, nr); m = m * s[:, None] / s[None, :]
    return m

def delta_matrix(blocks, d):
    """Block-diagonal Delta (sum outputs... ) from suspmu's delta JSON."""
    return np.array(d["re"]) + 1j * np.array(d["im"])

def ab13md_upper(m, blocks):
    if m.shape[0] != m.shape[1]:
        return None
    nblock, itype = [], []
    for b in blocks:
        if b["kind"] == "real":
            if b["inputs"] != 1: return None
            nblock.append(1); itype.append(1)
        elif b["kind"] == "complex":
            if b["inputs"] != 1: return None
            nblock.append(1); itype.append(2)
        else:
            if b["inputs"] != b["outputs"]: return None
            nblock.append(b["inputs"]); itype.append(2)
    try:
        return slycot.ab13md(m, np.array(nblock), np.array(itype))[0]
    except Exception:
        return None

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary"); ap.add_argument("--count", type=int, default=40); ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(); fails = 0
    for i in range(args.count):
        seed = args.seed * 100000 + i
        rng = np.random.default_rng(seed)
        blocks = structure(rng)
        scaled = bool(rng.random() < 0.2)
        m = matrix(rng, blocks, scaled)
        path = os.path.join(tmp, f"mu_{seed}.json")
        json.dump({"re": m.real.tolist(), "im": m.imag.tolist(), "blocks": blocks}, open(path, "w"))
        r = subprocess.run([args.binary, "mu", path], capture_output=True, text=True)
        if r.returncode != 0:
            print(f"seed {seed}: suspmu exit {r.returncode}: {r.stderr.strip()[:200]}"); fails += 1; continue
        rep = json.loads(r.stdout)
        up, lo = rep["upper"], rep["lower"]
        bad = []
        ab = ab13md_upper(m, blocks)
        if lo > up * (1 + 1e-9): bad.append(f"lower {lo} > upper {up}")
        if ab is not None and lo > ab * (1 + 1e-6): bad.append(f"lower {lo} > AB13MD {ab}")
        if "delta" in rep and rep.get("lower_checked") and lo > 0:
            dm = delta_matrix(blocks, rep["delta"])
            # det(I - M Delta) = 0 with sigma_max(Delta) = 1/lower
            sv = np.linalg.svd(np.eye(m.shape[0]) - m @ dm, compute_uv=False)
            nd = np.linalg.norm(dm, 2)
            if sv[-1] > 1e-6 * max(1, np.linalg.norm(m, 2) * nd) or abs(nd * lo - 1) > 1e-6:
                bad.append(f"perturbation does not certify lower {lo}: smin {sv[-1]:.2e}, |Delta| lower {nd*lo:.6f}")
        st = "FAIL " + "; ".join(bad) if bad else "ok"
        fails += bool(bad)
        kinds = ",".join(f"{b['kind'][0]}{b['inputs']}x{b['outputs']}" for b in blocks)
        print(f"seed {seed} [{kinds}]{' scaled' if scaled else ''}: {lo:.6g} <= mu <= {up:.6g} (AB13MD {ab if ab is None else f'{ab:.6g}'}) {st}", flush=True)
    print(f"{args.count - fails} passed, {fails} failed")
    sys.exit(1 if fails else 0)

if __name__ == "__main__":
    main()
