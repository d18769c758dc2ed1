#!/usr/bin/env python3
"""The scipy yardstick for `sysid fit-pump DIR --model boyle` (bench/compare.sh).

usage: pump_scipy.py DIR [REPEATS] [-- CMD...]

Fits the baseline Boyle-law pump model of docs/PHYSICS.md section 3 to the pump logs of a
data set written by `sysid synth DIR --kinds pump`, with scipy.optimize.least_squares
(trust-region reflective, bounds, a 2-point finite-difference Jacobian):

- geometry: A(d) = A2 for d <= l2, A1 for d > l1, linear between; V(d) = integral_0^d A;
- compression, check valve closed: the chamber gas C = P V is kept, P = C / V(d); the valve
  opens at P = P_t, and from there chamber and tank share their gas isothermally,
  P (V(d) + V_t) = P_t V_t + C; both at once: P = min(C / V, (P_t V_t + C) / (V + V_t));
- extension: the valve closes, the gas left expands, P = max(P0, C' / V(d));
- force F = (P - P0) A(d), compressive positive (Load = -F); tank gauge P_t - P0.

Each stroke segment is closed-form and vectorised with numpy; only the segments are
looped over. Parameters: V_t, bore1, bore2, l2, l1 and one initial tank pressure per log,
bounded as sysid bounds them. Residuals: force and tank pressure, each over its noise floor.
Prints the best in-process time of REPEATS fits (default 3; reading the CSVs not counted),
the rows, and the fitted values. With `-- CMD...`, CMD (the sysid fit) runs as a whole
process after each fit here, and its best wall time is printed first: the two take turns,
so that both meet the same load on a shared machine.
"""
import glob
import os
import subprocess
import sys
import time
import tomllib

import numpy as np
import pandas as pd
from scipy.optimize import least_squares


def read_log(path):
    """Time (s), d offset (mm, = Extension), Load (N), tank gauge (kPa) of a synth log."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().splitlines()
    names = next(i for i, l in enumerate(lines) if l.startswith("Time"))
    df = pd.read_csv(path, skiprows=list(range(names)) + [names + 1])
    return df["Time"].to_numpy(), df["Extension"].to_numpy(), df["Load"].to_numpy(), df["Tank pressure"].to_numpy()


def phases(d, w=5, eps=0.05):
    """Start and end of each run of one motion direction (-1 compressing, +1 extending),
    the direction taken from the trend over 2w samples; rests join the run before them."""
    trend = np.zeros_like(d)
    trend[w:-w] = d[2 * w:] - d[:-2 * w]
    sign = np.where(trend < -eps, -1, np.where(trend > eps, 1, 0))
    idx = np.where(sign != 0, np.arange(len(d)), 0)
    np.maximum.accumulate(idx, out=idx)
    sign = sign[idx]
    sign[sign == 0] = 1  # a rest before any motion: the chamber is open to the air
    edges = np.flatnonzero(np.diff(sign)) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [len(d)]))
    return [(s, e, sign[s]) for s, e in zip(starts, ends)]


class Log:
    def __init__(self, path, d_max, p0):
        t, ext, load, pt = read_log(path)
        self.d = (d_max + ext) * 1e-3  # m
        self.force = -load  # N, compressive positive
        self.pt = pt * 1e3 + p0  # Pa absolute
        self.runs = phases(ext)
        self.sigma_f = max(np.std(np.diff(self.force)) / np.sqrt(2), 1e-3)
        self.sigma_p = max(np.std(np.diff(self.pt)) / np.sqrt(2), 1.0)


def geometry(b1, b2, l2, l1):
    a1, a2 = np.pi * b1 * b1 / 4, np.pi * b2 * b2 / 4
    k = (a1 - a2) / (l1 - l2)
    v_l1 = a2 * l1 + 0.5 * k * (l1 - l2) ** 2

    def area(d):
        return np.where(d <= l2, a2, np.where(d > l1, a1, a2 + k * (d - l2)))

    def volume(d):
        x = np.clip(d - l2, 0.0, l1 - l2)
        return np.where(d > l1, v_l1 + a1 * (d - l1), a2 * d + 0.5 * k * x * x)

    return area, volume


def simulate(log, p, p_t0, p0):
    """Force (N) and tank pressure (Pa abs) of one log for p = (V_t, b1, b2, l2, l1) in SI."""
    v_t, b1, b2, l2, l1 = p
    area, volume = geometry(b1, b2, l2, max(l1, l2 + 5e-5))
    vol = volume(log.d)
    pc = np.empty_like(vol)
    tank = np.empty_like(vol)
    p_t, gas = p_t0, p0 * vol[0]
    for s, e, sign in log.runs:
        if sign < 0:  # compressing: the volume never grows back within the run
            v = np.minimum.accumulate(vol[s:e])
            pc[s:e] = np.minimum(gas / v, (p_t * v_t + gas) / (v + v_t))
            tank[s:e] = np.maximum(p_t, pc[s:e])
            p_t = tank[e - 1]
        else:  # extending: the valve is shut, the chamber refills at P0
            v = np.maximum.accumulate(vol[s:e])
            pc[s:e] = np.maximum(p0, gas / v)
            tank[s:e] = p_t
        gas = pc[e - 1] * v[-1]
    return (pc - p0) * area(log.d), tank


def fit(logs, rig):
    p0 = rig["p0"]
    k = len(logs)

    def residuals(x):
        p = (x[0] * 1e-6, x[1] * 1e-3, x[2] * 1e-3, x[3] * 1e-3, x[4] * 1e-3)
        out = []
        for j, log in enumerate(logs):
            f, pt = simulate(log, p, x[5 + j] * 1e3 + p0, p0)
            out.append((f - log.force) / log.sigma_f)
            out.append((pt - log.pt) / log.sigma_p)
        return np.concatenate(out)

    v, b1, b2, l2, l1, dmax = (rig[n] for n in ("v_t", "b1", "b2", "l2", "l1", "d_max"))
    x0 = [v, b1, b2, l2, l1] + [(log.pt[0] - p0) / 1e3 for log in logs]
    lo = [0.2 * v, 0.75 * b1, 0.75 * b2, 0.3 * l2, 0.3 * l2 + 0.05] + [-50.0] * k
    hi = [5 * v, 1.33 * b1, 1.33 * b2, dmax - 2, dmax] + [1000.0] * k
    return least_squares(residuals, x0, bounds=(lo, hi), x_scale="jac", method="trf")


def main():
    args = sys.argv[1:]
    cmd = args[args.index("--") + 1:] if "--" in args else None
    args = args[:args.index("--")] if "--" in args else args
    folder = args[0]
    repeats = int(args[1]) if len(args) > 1 else 3
    with open(os.path.join(folder, "rig.toml"), "rb") as f:
        toml = tomllib.load(f)
    rig = {
        "p0": toml["ambient"]["pressure_kpa"] * 1e3,
        "v_t": toml["tank"]["volume_ml"],
        "b1": toml["pump"]["stage1_bore_mm"],
        "b2": toml["pump"]["stage2_bore_mm"],
        "l2": toml["pump"]["transition_mm"][0],
        "l1": toml["pump"]["transition_mm"][1],
        "d_max": toml["pump"]["initial_length_mm"],
    }
    paths = sorted(glob.glob(os.path.join(folder, "instron", "pump", "*.csv")))
    logs = [Log(p, rig["d_max"], rig["p0"]) for p in paths]
    best, best_cmd = float("inf"), float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        res = fit(logs, rig)
        best = min(best, time.perf_counter() - t)
        if cmd:
            t = time.perf_counter()
            subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
            best_cmd = min(best_cmd, time.perf_counter() - t)
    rows = sum(len(log.d) for log in logs)
    names = ["V_t", "bore1", "bore2", "l2", "l1"] + [f"P_t0[{j}]" for j in range(len(logs))]
    values = " ".join(f"{n}={v:.4g}" for n, v in zip(names, res.x))
    first = f"{best_cmd:.4f} " if cmd else ""
    print(f"{first}{best:.4f} {rows} {res.nfev} chi2={2 * res.cost:.6g} {values}")


if __name__ == "__main__":
    main()
