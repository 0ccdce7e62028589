#!/usr/bin/env python3
"""Regenerate the example settlement profiles of tests/data/ (standard library only).

    python3 tests/data/make_profiles.py

Columns: chainage_m (m), settlement_mm (mm, positive = down).
* cosine_trough.csv  — one cosine trough, λ = 20 m, A = 15 mm, 0.25 m spacing, starting at 0 m.
* two_troughs.csv    — 10 m / 8 mm and 15 m / 12 mm troughs, 5 m apart, 0.5 m spacing.
* measured_like.csv  — a 30 m / 18 mm trough plus survey noise (Gaussian, σ = 0.3 mm,
                       random.Random(20261213)), levelled every 0.5 m, with 5 m of level
                       track before and after.
* bad_*.csv          — one malformed file per validation rule (see tests/check_cli.rs).
"""
import math
import os
import random

HERE = os.path.dirname(os.path.abspath(__file__))


def cosine(x, x0, lam, a):
    s = x - x0
    return 0.0 if s <= 0 or s >= lam else 0.5 * a * (1 - math.cos(2 * math.pi * s / lam))


def write(name, rows, header="chainage_m,settlement_mm"):
    with open(os.path.join(HERE, name), "w") as f:
        f.write(header + "\n")
        for r in rows:
            f.write(",".join(r if isinstance(r, tuple) else (r,)) + "\n")


def fmt(x, z):
    return (f"{x:.3f}", f"{z:.4f}")


write("cosine_trough.csv", [fmt(0.25 * i, cosine(0.25 * i, 0, 20, 15)) for i in range(81)])
write("two_troughs.csv", [fmt(0.5 * i, cosine(0.5 * i, 0, 10, 8) + cosine(0.5 * i, 15, 15, 12)) for i in range(61)])
rng = random.Random(20261213)
write("measured_like.csv", [fmt(0.5 * i, cosine(0.5 * i, 5, 30, 18) + rng.gauss(0, 0.3)) for i in range(81)])

good = [fmt(0.5 * i, cosine(0.5 * i, 0, 20, 10)) for i in range(41)]
def bad(name, i, row):
    rows = list(good)
    rows[i] = row
    write(name, rows)
bad("bad_nonnumeric.csv", 10, ("5.000", "abc"))
bad("bad_missing.csv", 10, ("5.000", ""))
bad("bad_nan.csv", 10, ("5.000", "NaN"))
bad("bad_decreasing.csv", 10, ("4.000", "1.0"))
bad("bad_duplicate.csv", 10, ("4.500", "1.0"))
bad("bad_spacing.csv", 10, ("6.500", "1.0"))
bad("bad_absurd.csv", 10, ("5.000", "750.0"))
write("bad_short.csv", good[:21])
write("bad_header.csv", good, header="x,z")
