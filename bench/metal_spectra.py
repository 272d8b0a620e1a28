"""Measured metal reflectance, spectrally, for the residual error of Prism's RGB metals.
Mitsuba 3's `scalar_spectral` smooth `conductor` with each named `material` is sampled at
incidence 0, 60 and 80 degrees for wavelengths 360 to 830 nm in 10 nm steps (its sample
weight is the Fresnel reflectance at those wavelengths). The result,
tests/peers/metal_spectra.json, is projected to RGB by Prism's own CIE integration in
crates/trace/tests/metal_spectra.rs and compared with the RGB Fresnel of Prism's named
metals.

  /root/.prism-peers/bin/python bench/metal_spectra.py
"""
import json
import math
import os

import mitsuba as mi

mi.set_variant("scalar_spectral")
here = os.path.dirname(os.path.abspath(__file__))
out = os.path.join(here, "..", "tests", "peers", "metal_spectra.json")
# Prism's symbol -> Mitsuba's material name.
METALS = {"Ag": "Ag", "Al": "Al", "Au": "Au", "Be": "Be", "Cr": "Cr", "Cu": "Cu", "Hg": "Hg",
          "Ir": "Ir", "Mo": "Mo", "Ni": "Ni_palik", "Rh": "Rh", "W": "W", "Na": "Na_palik"}
ANGLES = [0.0, 60.0, 80.0]
LAMBDA = [360.0 + 10.0 * i for i in range(48)]

result = {"angles_deg": ANGLES, "lambda_nm": LAMBDA, "metals": {}}
ctx = mi.BSDFContext()
for sym, name in METALS.items():
    bsdf = mi.load_dict({"type": "conductor", "material": name})
    rows = []
    for a in ANGLES:
        t = math.radians(a)
        row = []
        for i in range(0, len(LAMBDA), 4):
            si = mi.SurfaceInteraction3f()
            si.wi = mi.Vector3f(math.sin(t), 0.0, math.cos(t))
            ls = (LAMBDA[i:i + 4] + [LAMBDA[-1]] * 4)[:4]
            si.wavelengths = mi.Color4f(*ls) if hasattr(mi, "Color4f") else mi.Spectrum(ls)
            bs, w = bsdf.sample(ctx, si, 0.5, mi.Point2f(0.5, 0.5))
            row += [float(w[j]) for j in range(4)][: len(LAMBDA[i:i + 4])]
        rows.append(row)
    result["metals"][sym] = rows
with open(out, "w") as f:
    json.dump(result, f, indent=0)
print("wrote", out, "Au at 0 degrees, 400/550/700 nm:", result["metals"]["Au"][0][4], result["metals"]["Au"][0][19], result["metals"]["Au"][0][34])
