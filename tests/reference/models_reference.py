#!/usr/bin/env python3
"""Independent reference implementation of /work/shared/MODELS.md (softmesh).

Pure Python 3 standard library. Written from the specification only, without
looking at the Rust implementation, so that the two can be compared.

Run `python3 models_reference.py` to execute the self test, which checks every
number in the "Reference numbers" section of MODELS.md plus a set of internal
consistency properties. Exit status 0 on success, 1 on any mismatch.

Units: SI throughout (m, Pa, N, N*m, rad). Where the spec calibrates in mm or
degrees (actuator stiffness k(dl) and attenuation f(alpha)) the conversion is
done inside the function that needs it.
"""

import math
import sys

# ---------------------------------------------------------------------------
# Defaults (MODELS.md)
# ---------------------------------------------------------------------------

FINGER_DEFAULTS = {
    "length_m": 0.100,  # L
    "segments": 3,  # N
    "h0_m": 0.004,  # constraint layer thickness H0
    "h1_m": 0.011,  # H1 (centreline at H1 + H0 above bottom arc)
    "c10_pa": 120000.0,
    "c01_pa": 0.0,
    "gamma": 0.9,
    "r_lead_ohm": 0.0,
    "max_pressure_pa": 30000.0,
    "r0_ohm": 2.0,
    # bottom-layer strain per Pa and the noise-scaled held-back test
    "axial_strain_per_pa": 1.7e-8,
    "held_back_sigmas": 3.0,
    "resistance_noise_ohm": 5e-4,
    "pressure_noise_pa": 100.0,
    "free_bending_error": 0.06,
}

A_M = 9.35e-3  # actuator a
B_M = 31.27e-3  # actuator b
L0_ACT_M = 0.050  # actuator initial height l0
DA_M = 0.041  # actuator diameter d_a
DS_DEFAULT_M = math.sqrt(2.0) * DA_M  # circle diameter d_s
K_C0 = 2.7148  # N/mm
K_C1 = 0.0511  # N/mm^2
K_C2 = 0.0005  # N/mm^3
F_A0 = 0.971
F_A1 = 0.0188  # per degree


class ModelError(ValueError):
    """Input outside the model's domain."""


# ---------------------------------------------------------------------------
# Finger: pressure branch
# ---------------------------------------------------------------------------


def _mooney_g(lam, c10, c01):
    """Left-hand side of 2C10(1 - l^-3) + 2C01(l^-1 - l^-4) = p."""
    return 2.0 * c10 * (1.0 - lam ** -3) + 2.0 * c01 * (lam ** -1 - lam ** -4)


def _mooney_dg(lam, c10, c01):
    return 6.0 * c10 * lam ** -4 + 2.0 * c01 * (-(lam ** -2) + 4.0 * lam ** -5)


def stretch_from_pressure_closed(p, c10):
    """lambda' for C01 = 0: cbrt(2C10 / (2C10 - p))."""
    if not math.isfinite(p):
        raise ModelError("pressure must be finite")
    if p >= 2.0 * c10:
        raise ModelError("pressure %r >= 2*C10 = %r is out of range" % (p, 2.0 * c10))
    return (2.0 * c10 / (2.0 * c10 - p)) ** (1.0 / 3.0)


def stretch_from_pressure_general(p, c10, c01):
    """lambda' for general C01 by a bracketed 1-D root solve (bisection+Newton).

    g(l) is increasing from -inf (l -> 0+) up to its maximum at l_peak
    (l_peak = inf when C01 = 0; otherwise the largest root of g'(l) = 0),
    so the physical root is the unique one in (0, l_peak].
    """
    if not (math.isfinite(p) and math.isfinite(c10) and math.isfinite(c01)):
        raise ModelError("non-finite input")
    if c10 <= 0.0 or c01 < 0.0:
        raise ModelError("need C10 > 0, C01 >= 0")
    # upper end of the monotone branch
    if c01 == 0.0:
        sup = 2.0 * c10
        if p >= sup:
            raise ModelError("pressure out of range")
        hi = 1.0
        while _mooney_g(hi, c10, c01) < p:
            hi *= 2.0
            if hi > 1e12:
                raise ModelError("pressure out of range")
    else:
        # g'(l) = 0  <=>  6C10 l + 2C01(-l^3 + 4) = 0 (multiplying by l^5)
        # h(l) = -2C01 l^3 + 6C10 l + 8C01, decreasing for large l, h(1) > 0.
        def hq(l):
            return -2.0 * c01 * l ** 3 + 6.0 * c10 * l + 8.0 * c01

        a, b = 1.0, 2.0
        while hq(b) > 0.0:
            a, b = b, 2.0 * b
        for _ in range(200):
            m = 0.5 * (a + b)
            if hq(m) > 0.0:
                a = m
            else:
                b = m
        hi = 0.5 * (a + b)
        if p >= _mooney_g(hi, c10, c01):
            raise ModelError("pressure above the Mooney-Rivlin peak")
    lo = 1.0
    while _mooney_g(lo, c10, c01) > p:
        lo *= 0.5
        if lo < 1e-300:
            raise ModelError("pressure out of range")
    # bisection to a tight bracket, then Newton polish inside the bracket
    for _ in range(80):
        m = 0.5 * (lo + hi)
        if _mooney_g(m, c10, c01) < p:
            lo = m
        else:
            hi = m
        if hi - lo <= 1e-15 * hi:
            break
    x = 0.5 * (lo + hi)
    for _ in range(5):
        d = _mooney_dg(x, c10, c01)
        if d <= 0.0:
            break
        xn = x - (_mooney_g(x, c10, c01) - p) / d
        if not (lo <= xn <= hi):
            break
        if xn == x:
            break
        x = xn
    return x


def stretch_from_pressure(p, c10, c01=0.0):
    if c01 == 0.0:
        return stretch_from_pressure_closed(p, c10)
    return stretch_from_pressure_general(p, c10, c01)


def pressure_branch(p, cfg=FINGER_DEFAULTS):
    """Returns dict(lambda, theta, length, kappa) for one segment."""
    l0 = cfg["length_m"] / cfg["segments"]
    h0, h1 = cfg["h0_m"], cfg["h1_m"]
    lam = stretch_from_pressure(p, cfg["c10_pa"], cfg["c01_pa"])
    theta = l0 * (lam - 1.0) / (h1 + h0)
    length = l0 * lam
    return {"lambda": lam, "theta": theta, "length": length, "kappa": theta / length}


# ---------------------------------------------------------------------------
# Finger: resistance branch
# ---------------------------------------------------------------------------


def sensor_stretch(r_hat, gamma):
    """Root near 1 of c(l) = gamma l^3 - r_hat l + (1 - gamma) = 0.

    The root near 1 is the largest real root: it lies on the increasing branch
    l > l_min = sqrt(r_hat / (3 gamma)). Bracket [l_min, hi] and solve with
    safeguarded Newton (bisection fallback). No closed form is used.
    """
    if not (math.isfinite(r_hat) and math.isfinite(gamma)):
        raise ModelError("non-finite input")
    if not (0.0 < gamma <= 1.0):
        raise ModelError("gamma must be in (0, 1]")
    if r_hat <= 0.0:
        raise ModelError("normalised resistance must be > 0")

    def c(l):
        return (gamma * l * l - r_hat) * l + (1.0 - gamma)

    def dc(l):
        return 3.0 * gamma * l * l - r_hat

    lo = math.sqrt(r_hat / (3.0 * gamma))
    if c(lo) > 0.0:
        raise ModelError("no stretch root for this resistance")
    hi = max(lo, 1.0) * 2.0
    while c(hi) < 0.0:
        hi *= 2.0
    x = 1.0 if lo < 1.0 < hi else 0.5 * (lo + hi)
    for _ in range(200):
        fx = c(x)
        if fx == 0.0:
            return x
        if fx < 0.0:
            lo = x
        else:
            hi = x
        d = dc(x)
        xn = x - fx / d if d > 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-16 * abs(x) or hi - lo <= 4e-16 * hi:
            x = xn
            break
        x = xn
    return x


def resistance_branch(r_hat, p=0.0, cfg=FINGER_DEFAULTS):
    """The measured arc at pressure p: the bottom layer is l0 (1 + a p) long,
    the sensor H0 above it l0 lam_s, so theta = (l0 lam_s - l_b) / H0."""
    l0 = cfg["length_m"] / cfg["segments"]
    h0, h1 = cfg["h0_m"], cfg["h1_m"]
    lam_s = sensor_stretch(r_hat, cfg["gamma"])
    bottom = l0 * (1.0 + cfg["axial_strain_per_pa"] * p)
    theta = (l0 * lam_s - bottom) / h0
    length = bottom + theta * (h1 + h0)
    if not length > 0.0:
        # centreline would collapse (lam_s <= 1 - H0/(H1+H0)): no valid arc
        raise ModelError("normalised resistance %r gives a non-positive centreline length" % r_hat)
    return {"lambda": lam_s, "theta": theta, "length": length, "kappa": theta / length}


# ---------------------------------------------------------------------------
# Finger: shape and contact
# ---------------------------------------------------------------------------


def integrate_shape(segments):
    """segments: list of (kappa, arc_length). Base at origin, heading +y,
    positive kappa bends toward +x. Returns the tip (x, y).

    Uses the product-to-sum form of the MODELS.md increments, which is exact
    algebraically and stays accurate as kappa -> 0:
      cos a - cos(a+ks) = 2 sin(a + ks/2) sin(ks/2)
      sin(a+ks) - sin a = 2 cos(a + ks/2) sin(ks/2)
    """
    x = y = a = 0.0
    for kappa, s in segments:
        half = 0.5 * kappa * s
        if kappa == 0.0:
            chord = s
        else:
            chord = 2.0 * math.sin(half) / kappa
        mid = a + half
        x += chord * math.sin(mid)
        y += chord * math.cos(mid)
        a += kappa * s
    return x, y


def kappa_max(cfg=FINGER_DEFAULTS):
    return pressure_branch(cfg["max_pressure_pa"], cfg)["kappa"]


def delta_sigma(p, r_hat, cfg=FINGER_DEFAULTS):
    """sigma of delta kappa without contact: resistance and pressure noise
    through both branches (central differences) and the free-bending
    model's relative error, in quadrature."""
    sr = cfg["resistance_noise_ohm"] / cfg["r0_ohm"]
    dkr = (resistance_branch(r_hat + sr, p, cfg)["kappa"] - resistance_branch(r_hat - sr, p, cfg)["kappa"]) / 2.0
    sp = cfg["pressure_noise_pa"]
    try:
        dkp = (pressure_branch(p + sp, cfg)["kappa"] - pressure_branch(p - sp, cfg)["kappa"]) / 2.0
    except ModelError:
        dkp = 0.0
    model = cfg["free_bending_error"] * abs(pressure_branch(p, cfg)["kappa"])
    return math.sqrt(dkr * dkr + dkp * dkp + model * model)


def finger(p, r_hats=None, cfg=FINGER_DEFAULTS):
    """Mirror of `softmesh model finger`: returns the JSON-shaped dict."""
    n = cfg["segments"]
    pb = pressure_branch(p, cfg)
    segs = []
    if r_hats is None:
        for _ in range(n):
            segs.append(
                {
                    "pressure_curvature_per_m": pb["kappa"],
                    "resistance_curvature_per_m": None,
                    "delta_curvature_per_m": None,
                    "held_back": None,
                }
            )
        tip = integrate_shape([(pb["kappa"], pb["length"])] * n)
    else:
        if len(r_hats) != n:
            raise ModelError("need %d resistance ratios, got %d" % (n, len(r_hats)))
        shape = []
        for rh in r_hats:
            rb = resistance_branch(rh, p, cfg)
            dk = pb["kappa"] - rb["kappa"]
            segs.append(
                {
                    "pressure_curvature_per_m": pb["kappa"],
                    "resistance_curvature_per_m": rb["kappa"],
                    "delta_curvature_per_m": dk,
                    "held_back": dk > cfg["held_back_sigmas"] * delta_sigma(p, rh, cfg),
                }
            )
            shape.append((rb["kappa"], rb["length"]))
        tip = integrate_shape(shape)
    return {"segments": segs, "tip_m": [tip[0], tip[1]]}


# ---------------------------------------------------------------------------
# Joint kinematics
# ---------------------------------------------------------------------------


def psi(n):
    return [2.0 * math.pi * i / n for i in range(n)]


def configuration(lengths, ds=DS_DEFAULT_M):
    """Least-squares (L, kappa, beta, phi) from n >= 3 arc lengths."""
    n = len(lengths)
    if n < 3:
        raise ModelError("need at least 3 actuators")
    for l in lengths:
        if not math.isfinite(l):
            raise ModelError("non-finite length")
    ps = psi(n)
    big_l = math.fsum(lengths) / n
    u = -(2.0 / n) * math.fsum(l * math.cos(q) for l, q in zip(lengths, ps))
    v = -(2.0 / n) * math.fsum(l * math.sin(q) for l, q in zip(lengths, ps))
    beta = (2.0 / ds) * math.hypot(u, v)
    kappa = beta / big_l
    phi = math.atan2(v, u) if beta != 0.0 else 0.0
    return {"L": big_l, "kappa": kappa, "beta": beta, "phi": phi, "u": u, "v": v}


def arcs_from_chords(chords, ds=DS_DEFAULT_M):
    """l_i = l_mi * beta / tan(beta), beta = atan(kappa_m L_m)."""
    cm = configuration(chords, ds)
    t = cm["kappa"] * cm["L"]  # = beta_m
    if t == 0.0:
        return list(chords)
    beta = math.atan(t)
    scale = beta / math.tan(beta)
    return [l * scale for l in chords]


def lengths_from_config(big_l, beta, phi, n=4, ds=DS_DEFAULT_M):
    """Corrected eq 1: l_i = L - (d_s/2) beta cos(psi_i - phi)."""
    return [big_l - 0.5 * ds * beta * math.cos(q - phi) for q in psi(n)]


def _matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]


def _ry(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]


def pose(big_l, kappa, phi):
    """Returns (p, R) with R = Rz(phi) Ry(beta) Rz(-phi), beta = kappa L."""
    beta = kappa * big_l
    if kappa == 0.0:
        p = [0.0, 0.0, big_l]
    else:
        # (1 - cos b)/k = 2 sin^2(b/2)/k ; sin b / k  (stable forms)
        radial = 2.0 * math.sin(0.5 * beta) ** 2 / kappa
        p = [math.cos(phi) * radial, math.sin(phi) * radial, math.sin(beta) / kappa]
    rot = _matmul(_matmul(_rz(phi), _ry(beta)), _rz(-phi))
    return p, rot


def inverse_kinematics(position, n=4, ds=DS_DEFAULT_M):
    x, y, z = position
    for c in position:
        if not math.isfinite(c):
            raise ModelError("non-finite position")
    rho = math.hypot(x, y)
    denom = rho * rho + z * z
    if denom == 0.0:
        raise ModelError("position at the origin")
    kappa = 2.0 * rho / denom
    beta = math.atan2(kappa * z, 1.0 - kappa * rho)
    if kappa == 0.0:
        if z <= 0.0:
            raise ModelError("unreachable")
        big_l = z
    else:
        big_l = beta / kappa
    phi = math.atan2(y, x)
    return [big_l * (1.0 - 0.5 * kappa * ds * math.cos(phi - q)) for q in psi(n)]


# ---------------------------------------------------------------------------
# Actuator force and joint wrench
# ---------------------------------------------------------------------------


def a_eff():
    """Effective area in m^2: sqrt(3)(2a^2 + 5ab + 2b^2)/6."""
    return math.sqrt(3.0) * (2 * A_M * A_M + 5 * A_M * B_M + 2 * B_M * B_M) / 6.0


def stiffness_n_per_mm(dl_m):
    d = dl_m * 1000.0
    return K_C2 * d * d + K_C1 * d + K_C0


def attenuation(beta_rad):
    return F_A0 - F_A1 * math.degrees(beta_rad)


def actuator(p_pa, dl_m, beta_rad):
    """Returns (f, k [N/mm], F [N], T [N*m])."""
    f = attenuation(beta_rad)
    k_mm = stiffness_n_per_mm(dl_m)
    k_m = k_mm * 1000.0  # N/m
    force = f * a_eff() * p_pa - k_m * dl_m
    torque = k_m * DA_M * DA_M * beta_rad / 8.0
    return f, k_mm, force, torque


def wrench(lengths, pressures, beta, phi, ds=DS_DEFAULT_M):
    n = len(lengths)
    if len(pressures) != n:
        raise ModelError("pressure count != actuator count")
    ps = psi(n)
    forces, torques = [], []
    for l, p in zip(lengths, pressures):
        _, _, fi, ti = actuator(p, l - L0_ACT_M, beta)
        forces.append(fi)
        torques.append(ti)
    fz = math.fsum(forces)
    tsum = math.fsum(torques)
    tx = math.fsum(0.5 * ds * math.sin(q) * fi for q, fi in zip(ps, forces)) + tsum * math.sin(phi)
    ty = math.fsum(-0.5 * ds * math.cos(q) * fi for q, fi in zip(ps, forces)) - tsum * math.cos(phi)
    return {"force_z_n": fz, "torque_x_nm": tx, "torque_y_nm": ty, "_forces": forces, "_torques": torques}


def joint(values, chords=False, pressures=None, ds=DS_DEFAULT_M):
    """Mirror of `softmesh model joint`: returns the JSON-shaped dict."""
    if len(values) < 3:
        raise ModelError("need at least 3 lengths")
    arcs = arcs_from_chords(values, ds) if chords else list(values)
    cfg = configuration(arcs, ds)
    p, rot = pose(cfg["L"], cfg["kappa"], cfg["phi"])
    out = {
        "length_m": cfg["L"],
        "curvature_per_m": cfg["kappa"],
        "bend_rad": cfg["beta"],
        "direction_rad": cfg["phi"],
        "position_m": p,
        "rotation": rot,
        "arc_lengths_m": arcs,
    }
    if pressures is not None:
        w = wrench(arcs, pressures, cfg["beta"], cfg["phi"], ds)
        out["wrench"] = {k: w[k] for k in ("force_z_n", "torque_x_nm", "torque_y_nm")}
    return out


# ---------------------------------------------------------------------------
# Self test
# ---------------------------------------------------------------------------


class _Checker:
    def __init__(self):
        self.failures = []
        self.count = 0

    def close(self, name, got, want, tol):
        self.count += 1
        ok = math.isfinite(got) and abs(got - want) <= tol
        if not ok:
            self.failures.append("%s: got %.10g, want %.10g (tol %.3g)" % (name, got, want, tol))
        return ok

    def true(self, name, cond, detail=""):
        self.count += 1
        if not cond:
            self.failures.append("%s: %s" % (name, detail or "false"))


def self_test(verbose=True):
    ck = _Checker()
    cfg = FINGER_DEFAULTS

    # --- finger table (rounded to the printed digits: half a unit of the last)
    table = [
        (10e3, 1.014288, 0.031750, 1064.858),
        (20e3, 1.029428, 0.065397, 524.710),
        (30e3, 1.045516, 0.101146, 344.555),
    ]
    for p, lam, theta, r_mm in table:
        pb = pressure_branch(p, cfg)
        ck.close("finger lambda' @%g Pa" % p, pb["lambda"], lam, 0.5e-6 + 1e-12)
        ck.close("finger theta @%g Pa" % p, pb["theta"], theta, 0.5e-6 + 1e-12)
        ck.close("finger r=1/kappa_p @%g Pa [mm]" % p, 1000.0 / pb["kappa"], r_mm, 0.5e-3 + 1e-9)
        # general C01 solver agrees with closed form when C01 = 0
        lg = stretch_from_pressure_general(p, cfg["c10_pa"], 0.0)
        ck.close("general solver (C01=0) @%g Pa" % p, lg, pb["lambda"], 1e-14)
    for p in (-50e3, -20e3, -1.0, 0.0, 1.0, 100e3, 200e3, 239e3):
        lc = stretch_from_pressure_closed(p, cfg["c10_pa"])
        lg = stretch_from_pressure_general(p, cfg["c10_pa"], 0.0)
        ck.close("general solver (C01=0) @%g Pa" % p, lg, lc, 1e-13 * lc)
    # out of range -> error
    for p in (2.0 * cfg["c10_pa"], 3e5, float("nan"), float("inf")):
        try:
            stretch_from_pressure(p, cfg["c10_pa"], 0.0)
            ck.true("pressure %r rejected" % p, False, "no error")
        except ModelError:
            ck.true("pressure %r rejected" % p, True)
    # general C01 > 0: residual of the Mooney-Rivlin equation
    for c01 in (1e3, 2e4, 6e4):
        for p in (-30e3, 0.0, 10e3, 30e3, 90e3):
            lam = stretch_from_pressure_general(p, cfg["c10_pa"], c01)
            res = _mooney_g(lam, cfg["c10_pa"], c01) - p
            ck.close("Mooney residual C01=%g p=%g" % (c01, p), res, 0.0, 1e-8 * max(1.0, abs(p)))
            ck.true("Mooney monotone branch C01=%g p=%g" % (c01, p), _mooney_dg(lam, cfg["c10_pa"], c01) > 0.0)

    # --- resistance branch: residual, root near 1, and consistency with a
    # trigonometric closed form used only as an independent cross-check
    g = cfg["gamma"]
    ck.close("sensor stretch R^=1 -> 1", sensor_stretch(1.0, g), 1.0, 1e-15)
    for rh in (0.9, 0.99, 1.0, 1.0001, 1.01, 1.05, 1.1, 1.2, 1.25, 1.5):
        lam = sensor_stretch(rh, g)
        res = g * lam ** 3 - rh * lam + (1.0 - g)
        ck.close("cubic residual R^=%g" % rh, res, 0.0, 1e-14)
        # trig form of the largest root of l^3 - (rh/g) l + (1-g)/g = 0
        pp, qq = -rh / g, (1.0 - g) / g
        m = 2.0 * math.sqrt(-pp / 3.0)
        arg = 3.0 * qq / (pp * m)
        trig = m * math.cos(math.acos(max(-1.0, min(1.0, arg))) / 3.0)
        ck.close("trig cross-check R^=%g" % rh, lam, trig, 1e-12)
        ck.true("root near 1 R^=%g" % rh, abs(lam - 1.0) < 0.5, "lam=%r" % lam)
    # eq 16 approximation under-reads strain by ~5 % at gamma = 0.9: the exact
    # inverse of eq 15 for small strain gives (lam-1) ~ (R^-1)/(3g-1)... just
    # check the sign/size relationship to a linearisation: dR^/dl at 1 = 3g-1
    rh = 1.001
    lin = 1.0 + (rh - 1.0) / (3.0 * g - 1.0)
    ck.close("linearised stretch R^=1.001", sensor_stretch(rh, g), lin, 1e-6)

    # --- shape integration
    ck.true("straight shape", integrate_shape([(0.0, 0.1)]) == (0.0, 0.1))
    x, y = integrate_shape([(10.0, math.pi / 20.0)])  # quarter circle radius 0.1
    ck.close("quarter circle x", x, 0.1, 1e-15)
    ck.close("quarter circle y", y, 0.1, 1e-15)
    # formula exactly as printed in MODELS.md, for a non-trivial multi-segment
    segs = [(3.0, 0.035), (-2.0, 0.03), (7.5, 0.04)]
    xa = ya = aa = 0.0
    for k, s in segs:
        xa += (math.cos(aa) - math.cos(aa + k * s)) / k
        ya += (math.sin(aa + k * s) - math.sin(aa)) / k
        aa += k * s
    xb, yb = integrate_shape(segs)
    ck.close("shape vs printed formula x", xb, xa, 1e-14)
    ck.close("shape vs printed formula y", yb, ya, 1e-14)
    xs, ys = integrate_shape([(1e-12, 0.05)])
    ck.close("shape tiny kappa y", ys, 0.05, 1e-15)

    # finger tip for pressure branch equals arc of radius r, angle N*theta
    pb = pressure_branch(30e3, cfg)
    fr = finger(30e3, None, cfg)
    r = 1.0 / pb["kappa"]
    tot = 3.0 * pb["theta"]
    ck.close("finger tip x (pressure)", fr["tip_m"][0], r * (1 - math.cos(tot)), 1e-13)
    ck.close("finger tip y (pressure)", fr["tip_m"][1], r * math.sin(tot), 1e-13)
    # contact: resistance equal to free bending -> no contact; R^=1 at 30 kPa -> contact
    kmax = kappa_max(cfg)
    ck.close("kappa_max", kmax, 1000.0 / 344.555, 1e-5)
    fr = finger(30e3, [1.0, 1.0, 1.0], cfg)
    ck.true("held back when sensor unstretched at 30 kPa", all(s["held_back"] for s in fr["segments"]))
    # MODELS.md's forms (inextensible bottom layer) for the exact checks below
    cfg = dict(cfg, axial_strain_per_pa=0.0)
    # R^ matching kappa_p: invert the resistance branch to a given kappa
    th = pb["theta"]  # any; find R^ whose kappa_r = kappa_p by bisection
    lo, hi = 1.0, 1.3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if resistance_branch(mid, 30e3, cfg)["kappa"] < pb["kappa"]:
            lo = mid
        else:
            hi = mid
    fr = finger(30e3, [lo, lo, lo], cfg)
    ck.true("not held back when kappa_r == kappa_p", not any(s["held_back"] for s in fr["segments"]))
    ck.close("delta ~0 when kappa_r == kappa_p", fr["segments"][0]["delta_curvature_per_m"], 0.0, 1e-9)
    # resistance branch shape equals pressure branch shape when kappa match
    # (same theta*(H1+H0)/l0 -> same length) -> tips agree
    ck.close("tip agree x", fr["tip_m"][0], finger(30e3, None, cfg)["tip_m"][0], 1e-8)
    try:
        finger(10e3, [1.0, 1.0], cfg)
        ck.true("ratio count mismatch rejected", False)
    except ModelError:
        ck.true("ratio count mismatch rejected", True)

    # --- actuator reference numbers (P = 20 kPa, dl = 5 mm, beta = 10 deg)
    f, k_mm, fa, ta = actuator(20e3, 0.005, math.radians(10.0))
    ck.close("A_eff [mm^2]", a_eff() * 1e6, 1037.02, 0.005)
    ck.close("actuator f", f, 0.7830, 0.5e-4)
    ck.close("actuator k [N/mm]", k_mm, 2.9828, 0.5e-4)
    ck.close("actuator F_a [N]", fa, 1.3257, 0.5e-4)
    ck.close("actuator T_a [N*mm]", ta * 1000.0, 109.39, 0.005)

    # --- joint reference (55, 50, 45, 50) mm, d_s = sqrt(2) 41 mm
    ls = [0.055, 0.050, 0.045, 0.050]
    jc = configuration(ls)
    ck.close("joint L [mm]", jc["L"] * 1000.0, 50.0, 1e-12)
    ck.close("joint kappa [1/m]", jc["kappa"], 3.4493, 0.5e-4)
    ck.close("joint beta [deg]", math.degrees(jc["beta"]), 9.8815, 0.5e-4)
    # phi = 180 deg modulo 2 pi (rounding in sin(psi) may give -180 + eps)
    ck.close("joint phi [deg] (mod 360)", math.degrees(math.remainder(jc["phi"] - math.pi, 2 * math.pi)), 0.0, 1e-9)
    p, rot = pose(jc["L"], jc["kappa"], jc["phi"])
    for i, want in enumerate((-4.3010, 0.0, 49.7525)):
        ck.close("joint p[%d] [mm]" % i, p[i] * 1000.0, want, 0.5e-4)
    ik = inverse_kinematics(p)
    for i in range(4):
        ck.close("joint IK l%d [mm]" % (i + 1), ik[i] * 1000.0, ls[i] * 1000.0, 1e-9)
    # R is orthonormal, det 1, third column = tip tangent
    for i in range(3):
        for j in range(3):
            d = sum(rot[k][i] * rot[k][j] for k in range(3))
            ck.close("R^T R [%d][%d]" % (i, j), d, 1.0 if i == j else 0.0, 1e-14)
    b, ph = jc["beta"], jc["phi"]
    tang = (math.cos(ph) * math.sin(b), math.sin(ph) * math.sin(b), math.cos(b))
    for i in range(3):
        ck.close("R z-column[%d]" % i, rot[i][2], tang[i], 1e-14)
    # bends toward the shortest actuator (actuator 3 at psi = 180 deg)
    ck.true("bends toward shortest actuator", p[0] < 0.0)

    # least squares = paper's triple averaging for n = 4 (eq 2)
    import random

    rng = random.Random(1)
    for _ in range(20):
        n = rng.choice((3, 4, 5, 6))
        big_l = rng.uniform(0.03, 0.08)
        beta = math.radians(rng.uniform(0.0, 30.0))
        phi = rng.uniform(-math.pi, math.pi)
        ls = lengths_from_config(big_l, beta, phi, n)
        c = configuration(ls)
        ck.close("config round-trip L n=%d" % n, c["L"], big_l, 1e-14)
        ck.close("config round-trip beta n=%d" % n, c["beta"], beta, 1e-12)
        if beta > 1e-6:
            dphi = math.remainder(c["phi"] - phi, 2.0 * math.pi)
            ck.close("config round-trip phi n=%d" % n, dphi, 0.0, 1e-10)
        p, _ = pose(c["L"], c["kappa"], c["phi"])
        ik = inverse_kinematics(p, n)
        for i in range(n):
            ck.close("IK round-trip n=%d l%d" % (n, i + 1), ik[i], ls[i], 1e-13)
        # chords: uniform scale tan(beta)/beta maps back to the arcs
        if beta > 0.0:
            chords = [l * math.tan(beta) / beta for l in ls]
            arcs = arcs_from_chords(chords)
            for i in range(n):
                ck.close("chords->arcs n=%d l%d" % (n, i + 1), arcs[i], ls[i], 1e-14)
        # general-n wrench equals n = 4 specialisation
        if n == 4:
            pr = [rng.uniform(-2e4, 6e4) for _ in range(4)]
            w = wrench(ls, pr, c["beta"], c["phi"])
            fs, ts = w["_forces"], math.fsum(w["_torques"])
            ds = DS_DEFAULT_M
            tx = ts * math.sin(c["phi"]) + ds / 2 * (fs[1] - fs[3])
            ty = -ts * math.cos(c["phi"]) - ds / 2 * (fs[0] - fs[2])
            ck.close("wrench Tx n=4 form", w["torque_x_nm"], tx, 1e-14)
            ck.close("wrench Ty n=4 form", w["torque_y_nm"], ty, 1e-14)
            ck.close("wrench Fz", w["force_z_n"], sum(fs), 1e-12)
    # straight joint
    c = configuration([0.05] * 4)
    ck.close("straight joint beta ~0", c["beta"], 0.0, 1e-15)
    p, rot = pose(c["L"], c["kappa"], c["phi"])
    for i in range(3):
        ck.close("straight joint p[%d]" % i, p[i], [0.0, 0.0, 0.05][i], 1e-16)
        for j in range(3):
            ck.close("straight joint R[%d][%d]" % (i, j), rot[i][j], float(i == j), 1e-15)
    p, rot = pose(0.05, 0.0, 0.0)
    ck.true("kappa = 0 pose exact", p == [0.0, 0.0, 0.05] and rot == [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    ik = inverse_kinematics([0.0, 0.0, 0.05])
    ck.true("IK on axis", all(abs(l - 0.05) < 1e-15 for l in ik))
    # IK at phi = +-90 deg (eq 22's 0/0 case)
    for ph in (math.pi / 2, -math.pi / 2):
        ls = lengths_from_config(0.05, math.radians(20), ph, 4)
        c = configuration(ls)
        p, _ = pose(c["L"], c["kappa"], c["phi"])
        ik = inverse_kinematics(p)
        for i in range(4):
            ck.close("IK phi=%g l%d" % (ph, i + 1), ik[i], ls[i], 1e-13)
    try:
        configuration([0.05, 0.05])
        ck.true("2 lengths rejected", False)
    except ModelError:
        ck.true("2 lengths rejected", True)

    if verbose:
        for f_ in ck.failures:
            print("FAIL " + f_)
        print(
            "models_reference self_test: %d checks, %d failed"
            % (ck.count, len(ck.failures))
        )
    return not ck.failures


if __name__ == "__main__":
    sys.exit(0 if self_test() else 1)
