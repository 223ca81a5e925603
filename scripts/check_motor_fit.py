#!/usr/bin/env python3
"""Fits the motor models of `omobot fit-motors` with scipy.optimize.curve_fit, independently of the Rust code.

Same sample selection as omobot-drive: per wheel and direction, rows whose PWM has that sign with |PWM| >= 50 and
whose speed has the same sign. Prints JSON: {"paper"|"speed": [[b+, c+, b-, c-, se_b+, se_c+, se_b-, se_c-] per wheel]}.

Usage: python3 scripts/check_motor_fit.py LOG.csv        (needs numpy and scipy)
"""
import json
import sys

import numpy as np
from scipy.optimize import curve_fit


def read(path):
    rows = []
    for line in open(path):
        line = line.strip()
        if not line:
            continue
        v = [float(c) for c in line.split(",")]
        if len(v) == 5:
            rows.append(([v[0]] * 4, v[1:5]))
        else:
            rows.append(([v[1], v[3], v[5], v[7]], [v[0], v[2], v[4], v[6]]))
    return rows


def paper(w, b, c):  # u = b/ω + c
    return b / w + c


def speed(u, b, c):  # ω = b + c/u
    return b + c / u


def main():
    rows = read(sys.argv[1])
    out = {}
    for form in ("paper", "speed"):
        wheels = []
        for w in range(4):
            params, errs = [], []
            for sign in (1.0, -1.0):
                u = np.array([r[0][w] for r in rows if r[0][w] * sign >= 50 and r[1][w] * sign > 1e-6])
                s = np.array([r[1][w] for r in rows if r[0][w] * sign >= 50 and r[1][w] * sign > 1e-6])
                if form == "paper":
                    p, cov = curve_fit(paper, s, u, p0=(1.0, 1.0), maxfev=100000)
                else:
                    p, cov = curve_fit(speed, u, s, p0=(1.0, 1.0), maxfev=100000)
                params += [float(p[0]), float(p[1])]
                errs += [float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))]
            wheels.append(params + errs)
        out[form] = wheels
    print(json.dumps(out))


if __name__ == "__main__":
    main()
