#!/usr/bin/env python3
"""Dump Mitsuba 3's BSDF values pointwise, as a peer reference for Prism's BSDFs.

What it does
    Builds single Mitsuba 3 BSDFs with ``mi.load_dict`` (diffuse; roughconductor GGX
    isotropic and anisotropic with copper, silver and aluminium eta/k; roughdielectric
    GGX, reflection and transmission, viewer on both sides; roughplastic GGX; and the
    diffuse (non-delta) part of the smooth plastic), draws 2000 direction pairs per BSDF
    from a fixed numpy seed, and records for every pair Mitsuba's ``bsdf.eval`` and
    ``bsdf.pdf`` in the local shading frame (normal +z, tangent +x, bitangent +y), plus
    the cosine-free BSDF value f = eval / |cos(light)|.  It also runs sanity checks
    (printed to stderr, not stored): diffuse f = R/pi; roughconductor at normal
    incidence against the GGX formula by hand; and which Smith masking form (separable
    G1(wo)G1(wi) or height-correlated 1/(1+L(wo)+L(wi))) reproduces Mitsuba's eval for
    roughconductor, roughdielectric and roughplastic's specular lobe.

How to run (from the repository root)
    /root/.prism-peers/bin/python bench/mitsuba_bsdf_dump.py --out tests/peers/mitsuba_bsdf.json

    Uses the ``scalar_rgb`` variant (exact per-direction evaluation in float32), falling
    back to ``llvm_ad_rgb`` when it is not compiled in.  The last line on stdout is a
    one-line JSON summary: {"out", "cases", "pairs", "bytes", "variant"}.

Output format (JSON)
    {
      "generator": "bench/mitsuba_bsdf_dump.py ...",
      "mitsuba_version": "3.x.y", "variant": "scalar_rgb", "seed": N,
      "notes": "...conventions, column order...",
      "columns": ["wo_x", ..., "pdf"],
      "cases": [
        {"name": "...",
         "mitsuba": {the exact dict given to mi.load_dict},
         "params": {"model": "diffuse"|"roughconductor"|"roughdielectric"|"roughplastic"|"plastic",
                    only the keys that apply among: "reflectance", "eta", "k",
                    "alpha_u", "alpha_v", "specular_reflectance", "int_ior", "ext_ior",
                    "diffuse_reflectance", "nonlinear"},
         "mitsuba_internals": {...}   (plastic / roughplastic only: constants Mitsuba
                                       precomputes, recovered from its own eval),
         "pairs": [[wo_x,wo_y,wo_z, wi_x,wi_y,wi_z, f_r,f_g,f_b, eval_r,eval_g,eval_b, pdf], ...]}
      ]
    }
    wo = unit direction toward the viewer (Mitsuba's si.wi); wi = unit direction toward
    the light (the wo argument of Mitsuba's eval/pdf); both in the local frame.
    eval = f(wo, wi) * |wi.z| (Mitsuba's eval includes the foreshortening cosine of the
    light direction); f = eval / |wi.z| (0 where wi.z == 0).  Directions are the float32
    vectors actually passed to Mitsuba, written as the shortest decimals that parse back
    to exactly those float32 values; every other float has 7 significant digits.
"""

import argparse
import json
import math
import os
import sys

import numpy as np

import mitsuba as mi

SEED = 20240917
PAIRS = 2000
COLUMNS = ["wo_x", "wo_y", "wo_z", "wi_x", "wi_y", "wi_z",
           "f_r", "f_g", "f_b", "eval_r", "eval_g", "eval_b", "pdf"]

COPPER = ([0.2004, 0.9240, 1.1022], [3.9129, 2.4528, 2.1422])
SILVER = ([0.1553, 0.1167, 0.1384], [4.8283, 3.1222, 2.1470])
ALUMINIUM = ([1.6575, 0.8804, 0.5212], [9.2239, 6.2695, 4.8370])

NOTES = (
    "Local shading frame: normal +z, tangent (Mitsuba sh_frame.s, alpha_u axis) +x, "
    "bitangent (sh_frame.t, alpha_v axis) +y. wo = unit direction toward the viewer "
    "(Mitsuba si.wi, pbrt's wo); wi = unit direction toward the light (the wo argument "
    "of Mitsuba bsdf.eval/bsdf.pdf, pbrt's wi). Column order of each row of 'pairs': "
    "wo_x,wo_y,wo_z, wi_x,wi_y,wi_z, f_r,f_g,f_b, eval_r,eval_g,eval_b, pdf. "
    "IMPORTANT: Mitsuba's eval returns f(wo,wi) MULTIPLIED by the cosine |wi.z| of the "
    "light direction (foreshortening included); the eval_* columns are that raw value, "
    "and f_* = eval_* / |wi.z| is the cosine-free BSDF (0 where wi.z == 0). pdf is "
    "Mitsuba's bsdf.pdf: solid-angle density of the light direction wi given the viewer "
    "wo, under Mitsuba's own sampling strategy (GGX visible normals, sample_visible "
    "true; for roughdielectric including the Fresnel-weighted choice between reflection "
    "and transmission; for roughplastic the specular/diffuse mixture with weights "
    "(1-T(cos wo))*ws and T(cos wo)*(1-ws), ws = mean(specular)/(mean(diffuse)+"
    "mean(specular)); for plastic the cosine density times the diffuse selection "
    "probability (1-F(cos wo))(1-ws) / (F(cos wo) ws + (1-F(cos wo))(1-ws)), the "
    "specular lobe being a delta). BSDFContext default: TransportMode.Radiance, all "
    "components. roughdielectric transmission in Radiance mode (verified): eval = "
    "|(1-F(wo.m)) D(m) G1(wo,m) G1(wi,m) (wo.m)(wi.m)| / (|wo.z| (wo.m + eta wi.m)^2), "
    "eta = int_ior/ext_ior if wo.z>0 else ext_ior/int_ior, m = normalize(wo + eta wi) "
    "turned to +z: Walter et al.'s eta^2 numerator cancelled by the radiance scale "
    "1/eta^2 (as pbrt-v4 in Radiance mode; not symmetric under swapping wo and wi). "
    "roughdielectric: viewer on both sides (wo.z<0 means the viewer is inside, int_ior "
    "side), light uniform on the sphere. Other models are one-sided: viewer "
    "cos(theta) uniform in [0.05,1], light z uniform in [0.02,1]; they are zero for "
    "wo.z<=0 or wi.z<=0. plastic: only the diffuse (non-delta) part, light directions "
    "more than 1 degree away from the mirror direction of wo. Mitsuba's masking is "
    "separable Smith G1(wo)G1(wi) (checked by bench/mitsuba_bsdf_dump.py). Spectra: "
    "variant's RGB channels evaluated independently (rgb values taken as is, also eta/k "
    "above 1). Directions are normalised in float64, rounded to float32 and passed so "
    "to Mitsuba; the direction columns are written as the shortest decimals that "
    "parse back to exactly those float32 values, all other floats with 7 significant "
    "digits. params.alpha_u/alpha_v are GGX alphas "
    "(isotropic: equal). roughconductor params carry specular_reflectance [1,1,1] when "
    "the Mitsuba dict leaves the default. mitsuba_internals (plastic/roughplastic) are "
    "Mitsuba's precomputed constants recovered from its own eval with nonlinear=true "
    "and normal-incidence probes: plastic fdr_int (= mi.fresnel_diffuse_reflectance(1/eta)); "
    "roughplastic internal_reflectance and the 64-node external transmittance table "
    "T(mu_j), mu_j = max(1e-6, j/63), that Mitsuba interpolates linearly in cos(theta)."
)


def rgb(v):
    return {"type": "rgb", "value": list(v)}


def cases():
    out = []
    out.append(dict(
        name="diffuse",
        mitsuba={"type": "diffuse", "reflectance": rgb([0.2, 0.5, 0.8])},
        params={"model": "diffuse", "reflectance": [0.2, 0.5, 0.8]}))

    def conductor(name, metal, au, av, spec=None):
        eta, k = metal
        d = {"type": "roughconductor", "distribution": "ggx", "sample_visible": True}
        if au == av:
            d["alpha"] = au
        else:
            d["alpha_u"] = au
            d["alpha_v"] = av
        d["eta"] = rgb(eta)
        d["k"] = rgb(k)
        if spec is not None:
            d["specular_reflectance"] = rgb(spec)
        p = {"model": "roughconductor", "eta": list(eta), "k": list(k),
             "alpha_u": au, "alpha_v": av,
             "specular_reflectance": list(spec) if spec is not None else [1.0, 1.0, 1.0]}
        out.append(dict(name=name, mitsuba=d, params=p))

    conductor("roughconductor_copper_a0.1", COPPER, 0.1, 0.1)
    conductor("roughconductor_silver_a0.4", SILVER, 0.4, 0.4)
    conductor("roughconductor_copper_au0.05_av0.3", COPPER, 0.05, 0.3)
    conductor("roughconductor_aluminium_au0.5_av0.15", ALUMINIUM, 0.5, 0.15)
    conductor("roughconductor_copper_a0.25_specular", COPPER, 0.25, 0.25,
              spec=[0.9, 0.7, 0.5])

    for a in (0.2, 0.5):
        out.append(dict(
            name=f"roughdielectric_a{a}",
            mitsuba={"type": "roughdielectric", "distribution": "ggx",
                     "sample_visible": True, "alpha": a,
                     "int_ior": 1.5, "ext_ior": 1.0},
            params={"model": "roughdielectric", "alpha_u": a, "alpha_v": a,
                    "int_ior": 1.5, "ext_ior": 1.0}))

    for a in (0.1, 0.3):
        out.append(dict(
            name=f"roughplastic_a{a}",
            mitsuba={"type": "roughplastic", "distribution": "ggx",
                     "sample_visible": True, "alpha": a,
                     "diffuse_reflectance": rgb([0.6, 0.3, 0.1]),
                     "int_ior": 1.5, "ext_ior": 1.0, "nonlinear": False},
            params={"model": "roughplastic", "alpha_u": a, "alpha_v": a,
                    "int_ior": 1.5, "ext_ior": 1.0,
                    "diffuse_reflectance": [0.6, 0.3, 0.1], "nonlinear": False}))

    out.append(dict(
        name="plastic_diffuse_part",
        mitsuba={"type": "plastic", "diffuse_reflectance": rgb([0.6, 0.3, 0.1]),
                 "int_ior": 1.5, "ext_ior": 1.0, "nonlinear": False},
        params={"model": "plastic", "int_ior": 1.5, "ext_ior": 1.0,
                "diffuse_reflectance": [0.6, 0.3, 0.1], "nonlinear": False}))
    return out


# ----------------------------------------------------------------------------- directions

def _unit_f32(v):
    v = v / np.linalg.norm(v, axis=1, keepdims=True)  # float64
    return v.astype(np.float32)


def _dirs(z, phi):
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def draw_pairs(rng, n, model):
    two_sided = model == "roughdielectric"
    cz = rng.uniform(0.05, 1.0, n)
    if two_sided:
        cz = np.where(rng.random(n) < 0.5, cz, -cz)  # [0.05,1] or [-1,-0.05]
    wo = _unit_f32(_dirs(cz, rng.uniform(0.0, 2.0 * math.pi, n)))
    lo = -1.0 if two_sided else 0.02
    wi = _unit_f32(_dirs(rng.uniform(lo, 1.0, n), rng.uniform(0.0, 2.0 * math.pi, n)))
    if model == "plastic":
        # off the mirror direction: redraw lights within 1 degree of reflect(wo)
        cos_min = math.cos(math.radians(1.0))
        while True:
            mirror = wo.astype(np.float64) * np.array([-1.0, -1.0, 1.0])
            bad = np.sum(mirror * wi.astype(np.float64), axis=1) > cos_min
            if not bad.any():
                break
            m = int(bad.sum())
            wi[bad] = _unit_f32(_dirs(rng.uniform(lo, 1.0, m),
                                      rng.uniform(0.0, 2.0 * math.pi, m)))
    return wo, wi


# ----------------------------------------------------------------------------- mitsuba

def make_si(wo):
    si = mi.SurfaceInteraction3f()
    si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
    si.n = mi.Normal3f(0.0, 0.0, 1.0)
    si.uv = mi.Point2f(0.5, 0.5)
    si.wi = mi.Vector3f(float(wo[0]), float(wo[1]), float(wo[2]))
    return si


def _scalar(x):
    try:
        return float(x)
    except TypeError:
        return float(np.array(x).ravel()[0])


def _rgb3(c):
    a = np.array(c, dtype=np.float64).ravel()
    return a if a.size == 3 else np.repeat(a[:1], 3)


def evaluate(bsdf, wo, wi, ctx=None):
    ctx = ctx or mi.BSDFContext()
    si = make_si(wo)
    v = mi.Vector3f(float(wi[0]), float(wi[1]), float(wi[2]))
    return _rgb3(bsdf.eval(ctx, si, v)), _scalar(bsdf.pdf(ctx, si, v))


# ----------------------------------------------------------------------------- numpy models

def ggx_d(m, ax, ay):
    x, y, z = m[..., 0], m[..., 1], m[..., 2]
    d = 1.0 / (math.pi * ax * ay * ((x / ax) ** 2 + (y / ay) ** 2 + z * z) ** 2)
    return np.where(z > 0, d, 0.0)


def ggx_lambda(w, ax, ay):
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    t2 = ((ax * x) ** 2 + (ay * y) ** 2) / (z * z)
    return 0.5 * (-1.0 + np.sqrt(1.0 + t2))


def masking(w1, w2, m, ax, ay, form):
    chi = (np.sum(w1 * m, -1) * w1[..., 2] > 0) & (np.sum(w2 * m, -1) * w2[..., 2] > 0)
    l1, l2 = ggx_lambda(w1, ax, ay), ggx_lambda(w2, ax, ay)
    g = 1.0 / ((1 + l1) * (1 + l2)) if form == "separable" else 1.0 / (1 + l1 + l2)
    return np.where(chi, g, 0.0)


def fresnel_conductor(c, eta, k):
    n = (np.asarray(eta) + 1j * np.asarray(k))[None, :]
    c = np.asarray(c, dtype=np.float64)[:, None]
    ct = np.sqrt(1.0 - (1.0 - c * c) / (n * n))
    rs = (c - n * ct) / (c + n * ct)
    rp = (n * c - ct) / (n * c + ct)
    return 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)


def fresnel_dielectric(c, eta):
    c = np.asarray(c, dtype=np.float64)
    e = np.where(c < 0, 1.0 / eta, eta)
    c = np.abs(c)
    s2 = (1 - c * c) / (e * e)
    ct = np.sqrt(np.maximum(0.0, 1 - s2))
    rs = (c - e * ct) / (c + e * ct)
    rp = (e * c - ct) / (e * c + ct)
    return np.where(s2 >= 1, 1.0, 0.5 * (rs * rs + rp * rp))


def _n(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def model_conductor(wo, wi, p, form):
    ax, ay = p["alpha_u"], p["alpha_v"]
    m = _n(wo + wi)
    g = masking(wo, wi, m, ax, ay, form)
    F = fresnel_conductor(np.sum(wo * m, -1), p["eta"], p["k"])
    val = (ggx_d(m, ax, ay) * g / (4 * wo[:, 2]))[:, None] * F
    val *= np.asarray(p["specular_reflectance"])[None, :]
    ok = (wo[:, 2] > 0) & (wi[:, 2] > 0)
    return np.where(ok[:, None], val, 0.0)


def model_dielectric(wo, wi, p, form):
    a = p["alpha_u"]
    eta = p["int_ior"] / p["ext_ior"]
    ci, co = wo[:, 2], wi[:, 2]
    refl = ci * co > 0
    e = np.where(ci > 0, eta, 1.0 / eta)
    m = _n(wo + wi * np.where(refl, 1.0, e)[:, None])
    m = m * np.sign(m[:, 2])[:, None]
    dv, dl = np.sum(wo * m, -1), np.sum(wi * m, -1)
    F = fresnel_dielectric(dv, eta)
    D = ggx_d(m, a, a)
    G = masking(wo, wi, m, a, a, form)
    r = F * D * G / (4 * np.abs(ci))
    # Walter et al.'s BTDF times |wi.z|, with its eta_o^2 numerator cancelled by the
    # Radiance-mode scale 1/eta^2 (the same as pbrt-v4's Radiance-mode form)
    t = (1 - F) * D * G * np.abs(dv * dl) / (np.abs(ci) * (dv + e * dl) ** 2)
    # a refracted pair needs the light on the far side of the microfacet
    t = np.where(dv * dl < 0, t, 0.0)
    return np.repeat(np.where(refl, r, t)[:, None], 3, axis=1)


def model_plastic_specular(wo, wi, p, form):
    a = p["alpha_u"]
    eta = p["int_ior"] / p["ext_ior"]
    m = _n(wo + wi)
    F = fresnel_dielectric(np.sum(wo * m, -1), eta)
    val = F * ggx_d(m, a, a) * masking(wo, wi, m, a, a, form) / (4 * wo[:, 2])
    return np.repeat(val[:, None], 3, axis=1)


# ----------------------------------------------------------------------------- checks

def log(*a):
    print(*a, file=sys.stderr)


def rel_err(a, b, floor):
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), floor)))


def check_masking(label, wo, wi, ev, fn, p):
    wo64, wi64 = wo.astype(np.float64), wi.astype(np.float64)
    sel = np.max(ev, axis=1) > 1e-3 * np.max(ev)
    res = {}
    for form in ("separable", "height-correlated"):
        ref = fn(wo64, wi64, p, form)
        res[form] = rel_err(ev[sel], ref[sel], 1e-6)
    best = min(res, key=res.get)
    log(f"  masking {label}: max rel err vs separable {res['separable']:.2e}, "
        f"vs height-correlated {res['height-correlated']:.2e} over {int(sel.sum())} "
        f"pairs -> {best}")
    return best


def plastic_internals(case, bsdf):
    """Recover Mitsuba's precomputed constants from its own eval (nonlinear=true twin)."""
    d = dict(case["mitsuba"])
    d["nonlinear"] = True
    twin = mi.load_dict(d)
    eta = case["params"]["int_ior"] / case["params"]["ext_ior"]
    R = np.asarray(case["params"]["diffuse_reflectance"])
    z = np.array([0.0, 0.0, 1.0], dtype=np.float32)
    e_lin, _ = evaluate(bsdf, z, z, mi.BSDFContext(mi.TransportMode.Radiance,
                                                   mi.BSDFFlags.All, 1))
    e_nl, _ = evaluate(twin, z, z, mi.BSDFContext(mi.TransportMode.Radiance,
                                                  mi.BSDFFlags.All, 1))
    # e_lin = R K / (1 - Fi), e_nl = R K / (1 - R Fi), same K  =>  ratio r = (1-R Fi)/(1-Fi)
    r = e_lin[0] / e_nl[0]
    Fi = (r - 1.0) / (r - R[0])
    K = e_lin[0] * (1 - Fi) / R[0]  # = T(1)^2 / (pi eta^2)  (plastic: (1-F(1))^2/(pi eta^2))
    t1 = math.sqrt(K * math.pi * eta * eta)
    out = {}
    if case["params"]["model"] == "plastic":
        out["fdr_int"] = float(Fi)
        out["fdr_int_mi_fresnel_diffuse_reflectance"] = float(
            mi.fresnel_diffuse_reflectance(1.0 / eta))
        log(f"  plastic internals: fdr_int from eval {Fi:.6f}, "
            f"mi.fresnel_diffuse_reflectance(1/eta) {out['fdr_int_mi_fresnel_diffuse_reflectance']:.6f}; "
            f"1-F(1) from eval {t1:.6f} vs formula {1 - fresnel_dielectric(1.0, eta):.6f}")
        return out
    table = []
    for j in range(64):
        mu = max(1e-6, j / 63.0)
        v = np.array([math.sqrt(1 - mu * mu), 0.0, mu], dtype=np.float32)
        ev, _ = evaluate(bsdf, v, z, mi.BSDFContext(mi.TransportMode.Radiance,
                                                    mi.BSDFFlags.All, 1))
        # ev = R/(1-Fi) * T(mu) T(1) / (pi eta^2)    (light at the normal: cos = 1)
        table.append(float(ev[0] * (1 - Fi) * math.pi * eta * eta / (R[0] * t1)))
    out["internal_reflectance"] = float(Fi)
    out["external_transmittance_mu"] = "max(1e-6, j/63), j = 0..63"
    out["external_transmittance"] = table
    smooth = 1 - fresnel_dielectric(np.array([max(1e-6, j / 63) for j in range(64)]), eta)
    log(f"  {case['name']} internals: internal_reflectance {Fi:.6f} "
        f"(smooth-interface fdr_int {mi.fresnel_diffuse_reflectance(1.0 / eta):.6f}); "
        f"T(1) {table[-1]:.6f}, T(0.5) {np.interp(0.5, np.linspace(0, 1, 64), table):.6f}, "
        f"T(1e-6) {table[0]:.6f}; max |T - (1-F_smooth)| over mu >= 0.3: "
        f"{np.max(np.abs(np.array(table) - smooth)[19:]):.4f}")
    return out


def check_diffuse_part(case, bsdf, wo, wi, internals, n=400):
    """Rebuild the diffuse part from the recovered constants and compare with Mitsuba."""
    p = case["params"]
    eta = p["int_ior"] / p["ext_ior"]
    R = np.asarray(p["diffuse_reflectance"])
    ctx = mi.BSDFContext(mi.TransportMode.Radiance, mi.BSDFFlags.All, 1)
    n = min(n, len(wo))
    ed = np.array([evaluate(bsdf, wo[i], wi[i], ctx)[0] for i in range(n)])
    cv, cl = wo[:n, 2].astype(np.float64), wi[:n, 2].astype(np.float64)
    if p["model"] == "plastic":
        Fi = internals["fdr_int"]
        T = lambda mu: 1.0 - fresnel_dielectric(mu, eta)
    else:
        Fi = internals["internal_reflectance"]
        tab = np.asarray(internals["external_transmittance"])

        def T(mu):
            x = mu * 63.0
            j = np.minimum(np.floor(x).astype(int), 62)
            return tab[j] + (x - j) * (tab[j + 1] - tab[j])
    ref = (R / (1.0 - Fi))[None, :] * (T(cv) * T(cl) * cl / (math.pi * eta * eta))[:, None]
    log(f"  {case['name']} diffuse part = R/(1-Fint) * T(cos wo) T(cos wi) cos wi /(pi eta^2): "
        f"max rel err {rel_err(ed, ref, 1e-9):.2e} over {n} pairs")
    # the pdf of the full BSDF (default context), as described in the notes
    pdf = np.array([evaluate(bsdf, wo[i], wi[i])[1] for i in range(n)])
    ws = 1.0 / (float(np.mean(R)) + 1.0)
    if p["model"] == "plastic":
        Fv = fresnel_dielectric(cv, eta)
        pd = (1 - Fv) * (1 - ws) / (Fv * ws + (1 - Fv) * (1 - ws))
        want = pd * cl / math.pi
    else:
        a = p["alpha_u"]
        w1, w2 = wo[:n].astype(np.float64), wi[:n].astype(np.float64)
        m = _n(w1 + w2)
        g1 = 1.0 / (1.0 + ggx_lambda(w1, a, a)) * (np.sum(w1 * m, -1) > 0)
        ps = (1 - T(cv)) * ws / ((1 - T(cv)) * ws + T(cv) * (1 - ws))
        want = ps * ggx_d(m, a, a) * g1 / (4 * cv) + (1 - ps) * cl / math.pi
    log(f"  {case['name']} pdf = mixture in the notes: max rel err {rel_err(pdf, want, 1e-9):.2e}")


# ----------------------------------------------------------------------------- output

def fmt(x):
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite value {x}")
    s = format(x, ".7g")
    return "0" if s in ("0", "-0") else s


def fmt_f32(x):
    """Shortest decimal that parses back to exactly this float32."""
    s = np.format_float_positional(np.float32(x), unique=True, trim="-")
    assert np.float32(float(s)) == np.float32(x)
    return "0" if s in ("0", "-0") else s


def write_json(path, header, case_list):
    lines = ["{"]
    for k, v in header.items():
        lines.append(f" {json.dumps(k)}: {json.dumps(v)},")
    lines.append(f' "columns": {json.dumps(COLUMNS)},')
    lines.append(' "cases": [')
    for ci, c in enumerate(case_list):
        lines.append("  {")
        lines.append(f'   "name": {json.dumps(c["name"])},')
        lines.append(f'   "mitsuba": {json.dumps(c["mitsuba"])},')
        lines.append(f'   "params": {json.dumps(c["params"])},')
        if c.get("mitsuba_internals"):
            internals = {k: ([float(fmt(x)) for x in v] if isinstance(v, list)
                             else float(fmt(v)) if isinstance(v, float) else v)
                         for k, v in c["mitsuba_internals"].items()}
            lines.append(f'   "mitsuba_internals": {json.dumps(internals)},')
        lines.append('   "pairs": [')
        rows = c["pairs"]
        for ri, row in enumerate(rows):
            sep = "," if ri + 1 < len(rows) else ""
            lines.append("[" + ",".join([fmt_f32(x) for x in row[:6]] +
                                        [fmt(x) for x in row[6:]]) + "]" + sep)
        lines.append("   ]")
        lines.append("  }" + ("," if ci + 1 < len(case_list) else ""))
    lines.append(" ]")
    lines.append("}")
    text = "\n".join(lines) + "\n"
    json.loads(text)  # well-formed
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as fh:
        fh.write(text)
    return len(text.encode())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="tests/peers/mitsuba_bsdf.json")
    ap.add_argument("--pairs", type=int, default=PAIRS, help="direction pairs per case")
    args = ap.parse_args()

    variant = "scalar_rgb"
    if variant not in mi.variants():
        variant = "llvm_ad_rgb"
    mi.set_variant(variant)

    rng = np.random.default_rng(SEED)
    out_cases = []
    masking_found = {}
    for case in cases():
        p = case["params"]
        bsdf = mi.load_dict(case["mitsuba"])
        wo, wi = draw_pairs(rng, args.pairs, p["model"])
        ev = np.zeros((args.pairs, 3))
        pdf = np.zeros(args.pairs)
        for i in range(args.pairs):
            ev[i], pdf[i] = evaluate(bsdf, wo[i], wi[i])
        cos_l = np.abs(wi[:, 2].astype(np.float64))
        f = np.where(cos_l[:, None] > 0, ev / np.where(cos_l > 0, cos_l, 1.0)[:, None], 0.0)
        rows = np.concatenate([wo.astype(np.float64), wi.astype(np.float64), f, ev,
                               pdf[:, None]], axis=1)
        c = dict(case, pairs=rows.tolist())
        log(f"{case['name']}: {args.pairs} pairs, nonzero eval {int((ev.max(1) > 0).sum())}, "
            f"max eval {ev.max():.4g}, max pdf {pdf.max():.4g}")

        # ---- sanity checks (printed only)
        if p["model"] == "diffuse":
            want = np.asarray(p["reflectance"]) / math.pi
            log(f"  diffuse: max rel err |f - R/pi| = {rel_err(f, want[None, :], 1e-12):.2e}; "
                f"max rel err |pdf - cos/pi| = {rel_err(pdf, cos_l / math.pi, 1e-12):.2e}")
        if p["model"] == "roughconductor":
            z = np.array([0.0, 0.0, 1.0], dtype=np.float32)
            e0, p0 = evaluate(bsdf, z, z)
            ax, ay = p["alpha_u"], p["alpha_v"]
            D = 1.0 / (math.pi * ax * ay)  # GGX D at m = n; G1 = 1 at normal incidence
            F = fresnel_conductor(np.array([1.0]), p["eta"], p["k"])[0]
            hand = F * D * 1.0 / (4.0 * 1.0 * 1.0) * np.asarray(p["specular_reflectance"])
            log(f"  normal incidence mirror: mitsuba eval {e0}, hand F*D*G/(4 cos cos)*cos "
                f"{hand}, rel err {rel_err(e0, hand, 1e-12):.2e}; pdf {p0:.6g} vs D/4 "
                f"{D / 4:.6g}")
            masking_found[case["name"]] = check_masking(case["name"], wo, wi, ev,
                                                        model_conductor, p)
        if p["model"] == "roughdielectric":
            masking_found[case["name"]] = check_masking(case["name"], wo, wi, ev,
                                                        model_dielectric, p)
            # pdf: visible-normal density, Fresnel choice of reflection/transmission
            a, eta = p["alpha_u"], p["int_ior"] / p["ext_ior"]
            w1, w2 = wo.astype(np.float64), wi.astype(np.float64)
            refl = w1[:, 2] * w2[:, 2] > 0
            e = np.where(w1[:, 2] > 0, eta, 1.0 / eta)
            m = _n(w1 + w2 * np.where(refl, 1.0, e)[:, None])
            m = m * np.sign(m[:, 2])[:, None]
            dv, dl = np.sum(w1 * m, -1), np.sum(w2 * m, -1)
            F = fresnel_dielectric(dv, eta)
            g1 = np.where(dv * w1[:, 2] > 0, 1.0 / (1.0 + ggx_lambda(w1, a, a)), 0.0)
            pm = ggx_d(m, a, a) * g1 * np.abs(dv) / np.abs(w1[:, 2])
            want = np.where(refl, F * pm / (4 * np.abs(dl)),
                            np.where(dv * dl < 0, (1 - F) * pm * e * e * np.abs(dl)
                                     / (dv + e * dl) ** 2, 0.0))
            good = np.abs(dl) > 0.02  # refraction next to total internal reflection is
            #                          ill-conditioned in float32
            log(f"  pdf = F D G1(wo,m)|wo.m|/|wo.z| * jacobian (1-F for refraction): "
                f"max rel err {rel_err(pdf[good], want[good], 1e-6):.2e} where |wi.m| > 0.02, "
                f"{rel_err(pdf, want, 1e-6):.2e} over all {len(pdf)} pairs")
            nt = int(((wo[:, 2] * wi[:, 2]) < 0).sum())
            nb = int((wo[:, 2] < 0).sum())
            log(f"  {nt} transmission pairs, {nb} viewer-below pairs")
        if p["model"] == "roughplastic":
            spec_ctx = mi.BSDFContext(mi.TransportMode.Radiance, mi.BSDFFlags.All, 0)
            es = np.array([evaluate(bsdf, wo[i], wi[i], spec_ctx)[0]
                           for i in range(min(400, args.pairs))])
            n = len(es)
            masking_found[case["name"] + " (specular lobe)"] = check_masking(
                case["name"] + " specular lobe", wo[:n], wi[:n], es,
                model_plastic_specular, p)
        if p["model"] in ("roughplastic", "plastic"):
            c["mitsuba_internals"] = plastic_internals(case, bsdf)
            check_diffuse_part(case, bsdf, wo, wi, c["mitsuba_internals"])
        if p["model"] != "diffuse":
            # eval_pdf must agree with eval + pdf
            worst = 0.0
            for i in range(0, args.pairs, 50):
                si = make_si(wo[i])
                v = mi.Vector3f(*[float(x) for x in wi[i]])
                e2, p2 = bsdf.eval_pdf(mi.BSDFContext(), si, v)
                worst = max(worst, rel_err(_rgb3(e2), ev[i], 1e-9),
                            rel_err(np.array([_scalar(p2)]), np.array([pdf[i]]), 1e-9))
            log(f"  eval_pdf vs eval/pdf: max rel diff {worst:.1e}")
        out_cases.append(c)

    header = {
        "generator": "bench/mitsuba_bsdf_dump.py (Mitsuba 3 Python API, bsdf.eval/bsdf.pdf "
                     "on single BSDFs in the local frame)",
        "mitsuba_version": mi.__version__,
        "variant": variant,
        "seed": SEED,
        "notes": NOTES,
    }
    nbytes = write_json(args.out, header, out_cases)
    log("masking form per case: " + json.dumps(masking_found))
    print(json.dumps({"out": args.out, "cases": len(out_cases),
                      "pairs": sum(len(c["pairs"]) for c in out_cases),
                      "bytes": nbytes, "variant": variant}))


if __name__ == "__main__":
    main()
