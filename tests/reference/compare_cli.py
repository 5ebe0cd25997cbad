#!/usr/bin/env python3
"""Compare `softmesh model {joint,ik,finger}` against the independent Python
reference (models_reference.py) on seeded random in-range inputs, and check
that bad inputs are rejected with exit code 2 and a message on stderr.

    python3 compare_cli.py --bin PATH [--cases N] [--seed S] [--show K]

Prints `compare_cli: N passed, M failed` and exits 1 if anything failed.
Pure Python 3 standard library.
"""

import argparse
import json
import math
import os
import random
import subprocess
import sys

sys.dont_write_bytecode = True  # keep the source tree clean
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import models_reference as ref  # noqa: E402

REL_TOL = 1e-6
ABS_TOL = 1e-9
TWO_PI = 2.0 * math.pi


def fmt(x):
    """Shortest round-trip decimal, so the CLI sees exactly the same double."""
    return repr(float(x))


def fmt_list(xs):
    return ",".join(fmt(x) for x in xs)


# ---------------------------------------------------------------------------
# Comparison
# ---------------------------------------------------------------------------


def close(got, want):
    if not isinstance(got, (int, float)) or isinstance(got, bool):
        return False
    got = float(got)
    if not math.isfinite(got):
        return False
    return abs(got - want) <= max(REL_TOL * max(abs(got), abs(want)), ABS_TOL)


def close_angle(got, want):
    if not isinstance(got, (int, float)) or isinstance(got, bool):
        return False
    got = float(got)
    if not math.isfinite(got):
        return False
    d = abs(math.remainder(got - want, TWO_PI))
    return d <= max(REL_TOL * max(abs(want), 1.0), ABS_TOL)


class Mismatch(Exception):
    pass


def compare(got, want, path, errs, angle_paths=(), skip_paths=()):
    """Recursive comparison of a parsed JSON value against the reference."""
    if path in skip_paths:
        return
    if want is None:
        if got is not None:
            errs.append((path, got, None))
        return
    if isinstance(want, bool):
        if got is not want:
            errs.append((path, got, want))
        return
    if isinstance(want, (int, float)):
        ok = close_angle(got, want) if path in angle_paths else close(got, want)
        if not ok:
            errs.append((path, got, want))
        return
    if isinstance(want, (list, tuple)):
        if not isinstance(got, list) or len(got) != len(want):
            errs.append((path, got, want))
            return
        for i, (g, w) in enumerate(zip(got, want)):
            compare(g, w, "%s[%d]" % (path, i), errs, angle_paths, skip_paths)
        return
    if isinstance(want, dict):
        if not isinstance(got, dict):
            errs.append((path, got, want))
            return
        for k, w in want.items():
            sub = "%s.%s" % (path, k) if path else k
            if sub in skip_paths:
                continue
            if k not in got:
                errs.append((sub, "<missing>", w))
                continue
            compare(got[k], w, sub, errs, angle_paths, skip_paths)
        return
    raise TypeError("unexpected reference type at %s: %r" % (path, type(want)))


# ---------------------------------------------------------------------------
# Case generation
# ---------------------------------------------------------------------------


def gen_joint_cases(rng, n_cases):
    cases = []
    # fixed edge cases first
    cases.append({"values": [0.055, 0.050, 0.045, 0.050], "chords": False, "pressures": None, "ds": None})
    cases.append({"values": [0.05] * 4, "chords": False, "pressures": [2e4] * 4, "ds": None})
    cases.append({"values": [0.06] * 6, "chords": True, "pressures": None, "ds": None})
    cases.append(
        {"values": [0.055, 0.050, 0.045, 0.050], "chords": False, "pressures": [20e3, 10e3, 0.0, 30e3], "ds": None}
    )
    while len(cases) < n_cases:
        n = rng.choice((3, 4, 5, 6))
        big_l = rng.uniform(0.03, 0.08)
        beta = math.radians(rng.uniform(0.0, 30.0))
        phi = rng.uniform(-math.pi, math.pi)
        ds = rng.uniform(0.045, 0.075) if rng.random() < 0.3 else None
        arcs = ref.lengths_from_config(big_l, beta, phi, n, ds if ds else ref.DS_DEFAULT_M)
        chords = rng.random() < 0.35
        if chords:
            scale = math.tan(beta) / beta if beta > 0.0 else 1.0
            values = [l * scale for l in arcs]
        else:
            values = arcs
        if rng.random() < 0.5:
            values = [l + rng.uniform(-0.0005, 0.0005) for l in values]
        pressures = None
        if rng.random() < 0.5:
            pressures = [rng.uniform(-20e3, 60e3) for _ in range(n)]
        cases.append({"values": values, "chords": chords, "pressures": pressures, "ds": ds})
    return cases[:n_cases]


def joint_args(c):
    args = ["model", "joint", "--lengths=" + fmt_list(c["values"])]
    if c["chords"]:
        args.append("--chords")
    if c["pressures"] is not None:
        args.append("--pressures=" + fmt_list(c["pressures"]))
    if c["ds"] is not None:
        args.append("--ds=" + fmt(c["ds"]))
    return args


def joint_expected(c):
    ds = c["ds"] if c["ds"] is not None else ref.DS_DEFAULT_M
    want = ref.joint(c["values"], c["chords"], c["pressures"], ds)
    skip = []
    if want["bend_rad"] < 1e-9:
        skip.append("direction_rad")
    return want, ("direction_rad",), tuple(skip)


def gen_ik_cases(rng, n_cases):
    cases = []
    # fixed: the reference joint, phi = +-90 deg (eq 22's 0/0), on axis
    c = ref.configuration([0.055, 0.050, 0.045, 0.050])
    cases.append({"position": ref.pose(c["L"], c["kappa"], c["phi"])[0], "ds": None})
    for ph in (math.pi / 2, -math.pi / 2):
        b = math.radians(20.0)
        cases.append({"position": ref.pose(0.05, b / 0.05, ph)[0], "ds": None})
    cases.append({"position": [0.0, 0.0, 0.05], "ds": None})
    while len(cases) < n_cases:
        big_l = rng.uniform(0.025, 0.075)
        beta = math.radians(rng.uniform(0.0, 30.0))
        phi = rng.uniform(-math.pi, math.pi)
        ds = rng.uniform(0.045, 0.075) if rng.random() < 0.3 else None
        p, _ = ref.pose(big_l, beta / big_l, phi)
        cases.append({"position": p, "ds": ds})
    return cases[:n_cases]


def ik_args(c):
    args = ["model", "ik", "--position=" + fmt_list(c["position"])]
    if c["ds"] is not None:
        args.append("--ds=" + fmt(c["ds"]))
    return args


def ik_expected(c):
    ds = c["ds"] if c["ds"] is not None else ref.DS_DEFAULT_M
    return {"lengths_m": ref.inverse_kinematics(c["position"], 4, ds)}, (), ()


def gen_finger_cases(rng, n_cases):
    n = ref.FINGER_DEFAULTS["segments"]
    cases = [
        {"pressure": 0.0, "ratios": None},
        {"pressure": 0.0, "ratios": [1.0] * n},
        {"pressure": 30000.0, "ratios": None},
        {"pressure": 30000.0, "ratios": [1.0, 1.01, 1.25]},
        {"pressure": -20000.0, "ratios": [1.1, 1.2, 1.0]},
    ]
    while len(cases) < n_cases:
        p = rng.uniform(-20000.0, 30000.0)
        r = rng.random()
        if r < 0.35:
            ratios = None
        elif r < 0.7:
            ratios = [rng.uniform(1.0, 1.25) for _ in range(n)]
        else:
            # near the free-bending value, so both contact outcomes occur
            ratios = [rng.uniform(1.0, 1.03) for _ in range(n)]
        cases.append({"pressure": p, "ratios": ratios})
    return cases[:n_cases]


def finger_args(c):
    args = ["model", "finger", "--pressure=" + fmt(c["pressure"])]
    if c["ratios"] is not None:
        args.append("--resistance-ratios=" + fmt_list(c["ratios"]))
    return args


def finger_expected(c):
    want = ref.finger(c["pressure"], c["ratios"])
    skip = []
    if c["ratios"] is not None:
        z = ref.FINGER_DEFAULTS["held_back_sigmas"]
        for i, s in enumerate(want["segments"]):
            tau = z * ref.delta_sigma(c["pressure"], c["ratios"][i])
            if abs(s["delta_curvature_per_m"] - tau) <= 1e-9 * max(1.0, tau):
                skip.append("segments[%d].held_back" % i)  # on the threshold
    return want, (), tuple(skip)


BAD_INPUTS = [
    ("finger: pressure = 2*C10", ["model", "finger", "--pressure=240000"]),
    ("finger: pressure > 2*C10", ["model", "finger", "--pressure=300000"]),
    ("finger: pressure = 2*C10 with ratios", ["model", "finger", "--pressure=240000.0", "--resistance-ratios=1.1,1.1,1.1"]),
    ("finger: non-numeric pressure", ["model", "finger", "--pressure=abc"]),
    ("finger: NaN pressure", ["model", "finger", "--pressure=NaN"]),
    ("finger: missing pressure", ["model", "finger"]),
    ("finger: 2 ratios for 3 segments", ["model", "finger", "--pressure=10000", "--resistance-ratios=1.1,1.2"]),
    ("finger: 4 ratios for 3 segments", ["model", "finger", "--pressure=10000", "--resistance-ratios=1.1,1.2,1.1,1.0"]),
    ("finger: non-numeric ratio", ["model", "finger", "--pressure=10000", "--resistance-ratios=1.1,x,1.2"]),
    ("finger: NaN ratio", ["model", "finger", "--pressure=10000", "--resistance-ratios=1.1,NaN,1.2"]),
    ("joint: 2 lengths", ["model", "joint", "--lengths=0.05,0.05"]),
    ("joint: 1 length", ["model", "joint", "--lengths=0.05"]),
    ("joint: 2 chords", ["model", "joint", "--lengths=0.05,0.05", "--chords"]),
    ("joint: non-numeric length", ["model", "joint", "--lengths=0.05,abc,0.05,0.05"]),
    ("joint: NaN length", ["model", "joint", "--lengths=0.05,NaN,0.05,0.05"]),
    ("joint: missing lengths", ["model", "joint"]),
    ("joint: pressure count mismatch", ["model", "joint", "--lengths=0.05,0.05,0.05,0.05", "--pressures=1000,2000,3000"]),
    ("joint: non-numeric pressure", ["model", "joint", "--lengths=0.05,0.05,0.05,0.05", "--pressures=1000,2000,x,4000"]),
    ("joint: NaN pressure", ["model", "joint", "--lengths=0.05,0.05,0.05,0.05", "--pressures=1000,NaN,3000,4000"]),
    ("joint: non-numeric ds", ["model", "joint", "--lengths=0.05,0.05,0.05,0.05", "--ds=wide"]),
    ("joint: NaN ds", ["model", "joint", "--lengths=0.05,0.05,0.05,0.05", "--ds=NaN"]),
    ("ik: 2 components", ["model", "ik", "--position=0.01,0.05"]),
    ("ik: 4 components", ["model", "ik", "--position=0.01,0.0,0.05,0.0"]),
    ("ik: non-numeric", ["model", "ik", "--position=0.01,y,0.05"]),
    ("ik: NaN", ["model", "ik", "--position=0.01,0.0,NaN"]),
    ("ik: missing position", ["model", "ik"]),
]


# ---------------------------------------------------------------------------
# Runner
# ---------------------------------------------------------------------------


def run(binary, args, timeout=60):
    try:
        cp = subprocess.run([binary] + args, capture_output=True, text=True, timeout=timeout)
        return cp.returncode, cp.stdout, cp.stderr
    except subprocess.TimeoutExpired:
        return None, "", "timeout after %ss" % timeout
    except OSError as e:
        return None, "", "could not run: %s" % e


def short(v, limit=300):
    s = json.dumps(v) if not isinstance(v, str) else v
    return s if len(s) <= limit else s[:limit] + "..."


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", required=True, help="path to the softmesh executable")
    ap.add_argument("--cases", type=int, default=100, help="random cases per subcommand")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--show", type=int, default=10, help="failures to list")
    a = ap.parse_args(argv)

    passed = 0
    failures = []  # (label, cmdline, details)

    if not (os.path.isfile(a.bin) and os.access(a.bin, os.X_OK)):
        failures.append(("setup", [], "binary %r not found or not executable" % a.bin))
    else:
        rng = random.Random(a.seed)
        suites = [
            ("joint", gen_joint_cases(rng, a.cases), joint_args, joint_expected),
            ("ik", gen_ik_cases(rng, a.cases), ik_args, ik_expected),
            ("finger", gen_finger_cases(rng, a.cases), finger_args, finger_expected),
        ]
        for name, cases, mkargs, mkwant in suites:
            for i, c in enumerate(cases):
                args = mkargs(c)
                label = "%s #%d" % (name, i)
                want, angle_paths, skip = mkwant(c)
                rc, out, err = run(a.bin, args)
                if rc != 0:
                    failures.append((label, args, "exit %r, stderr: %s" % (rc, short(err.strip()))))
                    continue
                try:
                    got = json.loads(out)
                except ValueError as e:
                    failures.append((label, args, "stdout is not JSON (%s): %s" % (e, short(out))))
                    continue
                errs = []
                compare(got, want, "", errs, angle_paths, skip)
                if name == "joint":
                    if c["pressures"] is None and got.get("wrench") is not None:
                        errs.append(("wrench", got.get("wrench"), "absent or null without --pressures"))
                    d = got.get("direction_rad")
                    if isinstance(d, (int, float)) and not (-math.pi - 1e-12 < d <= math.pi + 1e-12):
                        errs.append(("direction_rad range (-pi, pi]", d, want["direction_rad"]))
                if errs:
                    details = "; ".join(
                        "%s: cli=%s ref=%s" % (p, short(g, 120), short(w, 120)) for p, g, w in errs[:6]
                    )
                    if len(errs) > 6:
                        details += "; (+%d more fields)" % (len(errs) - 6)
                    failures.append((label, args, details))
                else:
                    passed += 1

        for label, args in BAD_INPUTS:
            rc, out, err = run(a.bin, args)
            if rc == 2 and err.strip():
                passed += 1
            else:
                failures.append(
                    (
                        "bad input: " + label,
                        args,
                        "want exit 2 + stderr message; got exit %r, stderr=%r, stdout=%s"
                        % (rc, short(err.strip(), 200), short(out.strip(), 200)),
                    )
                )

    for label, args, details in failures[: a.show]:
        if args:
            print("FAIL %s\n  cmd: %s\n  %s" % (label, " ".join([os.path.basename(a.bin)] + list(args)), details))
        else:
            print("FAIL %s\n  %s" % (label, details))
    if len(failures) > a.show:
        print("... %d more failures not shown (use --show)" % (len(failures) - a.show))
    print("compare_cli: %d passed, %d failed" % (passed, len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
