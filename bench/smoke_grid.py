"""A heterogeneous medium for the peer check of Prism's density grids: a box of smoke with
two lumps of density (a 20 x 16 x 12 grid, so a swapped axis shows), coloured albedo and
forward scattering, in a Cornell box lit from the ceiling. This script writes the grid
(tests/peers/smoke_grid.vol, Mitsuba's format), the same scene for Mitsuba 3
(smoke_grid.xml, `heterogeneous` + `gridvolume`) and for pbrt-v4 (smoke_grid.pbrt,
`uniformgrid` with the densities inline), then renders the XML with Mitsuba's volpath,
32 x 32 pixels, 4 x 4096 spp averaged, into tests/peers/smoke_grid_mitsuba.exr. The grid's
outer layer is zero, where pbrt (fading to zero) and Mitsuba (clamping) would differ, so
both files describe one medium. crates/trace/tests/density_grids.rs holds Prism's renders of
both files to the image.

  /root/.prism-peers/bin/python bench/smoke_grid.py [--files-only]
"""
import os
import struct
import sys

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
out = os.path.join(here, "..", "tests", "peers")
NX, NY, NZ = 20, 16, 12
SIGMA_T = 8.0
ALBEDO = (0.9, 0.7, 0.5)
G = 0.4
# The smoke fills [-0.6, 0.6] x [0.2, 1.4] x [-0.6, 0.6]: the unit cube scaled by 1.2 and
# moved by (-0.6, 0.2, -0.6).
SIZE, LOW = 1.2, (-0.6, 0.2, -0.6)


def density():
    x = (np.arange(NX) + 0.5) / NX
    y = (np.arange(NY) + 0.5) / NY
    z = (np.arange(NZ) + 0.5) / NZ
    zz, yy, xx = np.meshgrid(z, y, x, indexing="ij")
    d = np.exp(-((xx - 0.35) ** 2 + (yy - 0.4) ** 2 + (zz - 0.5) ** 2) / (2 * 0.15**2))
    d += 0.6 * np.exp(-((xx - 0.7) ** 2 + (yy - 0.7) ** 2 + (zz - 0.45) ** 2) / (2 * 0.1**2))
    d[0, :, :] = d[-1, :, :] = 0
    d[:, 0, :] = d[:, -1, :] = 0
    d[:, :, 0] = d[:, :, -1] = 0
    return d.astype(np.float32)  # [z][y][x]


def write_vol(path, d):
    with open(path, "wb") as f:
        f.write(b"VOL\x03")
        f.write(struct.pack("<iiiii", 1, NX, NY, NZ, 1))
        f.write(struct.pack("<6f", 0, 0, 0, 1, 1, 1))
        f.write(d.tobytes())


# The room: (name, corners counter-clockwise seen from inside, reflectance).
WHITE, RED, GREEN = (0.725, 0.71, 0.68), (0.63, 0.065, 0.05), (0.14, 0.45, 0.091)
QUADS = [
    ("floor", [(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)], WHITE),
    ("ceiling", [(-1, 2, -1), (1, 2, -1), (1, 2, 1), (-1, 2, 1)], WHITE),
    ("back", [(-1, 0, -1), (1, 0, -1), (1, 2, -1), (-1, 2, -1)], WHITE),
    ("left", [(-1, 0, 1), (-1, 0, -1), (-1, 2, -1), (-1, 2, 1)], RED),
    ("right", [(1, 0, -1), (1, 0, 1), (1, 2, 1), (1, 2, -1)], GREEN),
]
LIGHT = [(-0.25, 1.98, -0.2), (0.25, 1.98, -0.2), (0.25, 1.98, 0.2), (-0.25, 1.98, 0.2)]
RADIANCE = 15.0


def fmt(v):
    return ", ".join(f"{c:g}" for c in v)


def xml():
    lines = [
        "<!-- Written by bench/smoke_grid.py: a smoke grid (smoke_grid.vol) in a Cornell box. -->",
        '<scene version="3.0.0">',
        '  <default name="res" value="32"/>',
        '  <default name="spp" value="64"/>',
        '  <integrator type="volpath"><integer name="max_depth" value="8"/></integrator>',
        '  <sensor type="perspective">',
        '    <float name="fov" value="40"/>',
        '    <transform name="to_world"><lookat origin="0, 1, 4.2" target="0, 1, 0" up="0, 1, 0"/></transform>',
        '    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>',
        '    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="tent"/></film>',
        "  </sensor>",
        '  <medium type="heterogeneous" id="smoke">',
        '    <volume name="sigma_t" type="gridvolume">',
        '      <string name="filename" value="smoke_grid.vol"/>',
        f'      <transform name="to_world"><scale value="{SIZE}"/><translate value="{fmt(LOW)}"/></transform>',
        "    </volume>",
        f'    <rgb name="albedo" value="{fmt(ALBEDO)}"/>',
        f'    <float name="scale" value="{SIGMA_T}"/>',
        f'    <phase type="hg"><float name="g" value="{G}"/></phase>',
        "  </medium>",
    ]
    for name, quad, rho in QUADS + [("light", LIGHT, (0, 0, 0))]:
        lines.append(f'  <shape type="obj" id="{name}"><string name="filename" value="smoke_grid_{name}.obj"/>')
        lines.append(f'    <bsdf type="diffuse"><rgb name="reflectance" value="{fmt(rho)}"/></bsdf>')
        if name == "light":
            lines.append(f'    <emitter type="area"><rgb name="radiance" value="{fmt((RADIANCE,) * 3)}"/></emitter>')
        lines.append("  </shape>")
    c = tuple(lo + SIZE / 2 for lo in LOW)
    lines += [
        '  <shape type="cube">',
        f'    <transform name="to_world"><scale value="{SIZE / 2}"/><translate value="{fmt(c)}"/></transform>',
        '    <bsdf type="null"/>',
        '    <ref name="interior" id="smoke"/>',
        "  </shape>",
        "</scene>",
    ]
    return "\n".join(lines) + "\n"


def obj(quad):
    v = "".join(f"v {fmt(p).replace(',', '')}\n" for p in quad)
    return v + "f 1 2 3\nf 1 3 4\n"


def pbrt(d):
    lines = [
        "# Written by bench/smoke_grid.py: smoke_grid.xml for pbrt-v4, the grid inline.",
        "# pbrt's camera space is left-handed: the Scale mirrors its image to Mitsuba's.",
        "Scale -1 1 1",
        "LookAt 0 1 4.2  0 1 0  0 1 0",
        'Camera "perspective" "float fov" [ 40 ]',
        'Sampler "independent" "integer pixelsamples" [ 64 ]',
        'Integrator "volpath" "integer maxdepth" [ 7 ]',
        'PixelFilter "triangle" "float xradius" [ 1 ] "float yradius" [ 1 ]',
        'Film "rgb" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ] "string filename" [ "smoke_grid.exr" ]',
        "WorldBegin",
        "AttributeBegin",
        f"  Translate {fmt(LOW).replace(',', '')}",
        f"  Scale {SIZE} {SIZE} {SIZE}",
        '  MakeNamedMedium "smoke" "string type" [ "uniformgrid" ]',
        f'    "integer nx" [ {NX} ] "integer ny" [ {NY} ] "integer nz" [ {NZ} ]',
        f'    "rgb sigma_a" [ {" ".join(f"{SIGMA_T * (1 - a):g}" for a in ALBEDO)} ]',
        f'    "rgb sigma_s" [ {" ".join(f"{SIGMA_T * a:g}" for a in ALBEDO)} ]',
        f'    "float g" [ {G} ]',
        '    "float density" [',
    ]
    flat = d.reshape(-1)
    for i in range(0, flat.size, 12):
        lines.append("      " + " ".join(f"{v:.6g}" for v in flat[i : i + 12]))
    lines.append("    ]")
    lines.append("AttributeEnd")

    def mesh(quad):
        pts = " ".join(f"{fmt(p).replace(',', '')}" for p in quad)
        return f'  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ {pts} ]'

    for name, quad, rho in QUADS:
        lines += ["AttributeBegin", f'  Material "diffuse" "rgb reflectance" [ {fmt(rho).replace(",", "")} ]', mesh(quad), "AttributeEnd"]
    lines += [
        "AttributeBegin",
        f'  AreaLightSource "diffuse" "rgb L" [ {RADIANCE} {RADIANCE} {RADIANCE} ]',
        '  Material "diffuse" "rgb reflectance" [ 0 0 0 ]',
        mesh(LIGHT),
        "AttributeEnd",
        "AttributeBegin",
        '  MediumInterface "smoke" ""',
        '  Material "interface"',
        f"  Translate {fmt(LOW).replace(',', '')}",
        f"  Scale {SIZE} {SIZE} {SIZE}",
        '  Shape "trianglemesh" "integer indices" [ 0 2 1 0 3 2  4 5 6 4 6 7  0 1 5 0 5 4  3 7 6 3 6 2  0 4 7 0 7 3  1 2 6 1 6 5 ]',
        '    "point3 P" [ 0 0 0  1 0 0  1 1 0  0 1 0  0 0 1  1 0 1  1 1 1  0 1 1 ]',
        "AttributeEnd",
    ]
    return "\n".join(lines) + "\n"


def main():
    d = density()
    write_vol(os.path.join(out, "smoke_grid.vol"), d)
    with open(os.path.join(out, "smoke_grid.xml"), "w") as f:
        f.write(xml())
    for name, quad, _ in QUADS + [("light", LIGHT, None)]:
        with open(os.path.join(out, f"smoke_grid_{name}.obj"), "w") as f:
            f.write(obj(quad))
    with open(os.path.join(out, "smoke_grid.pbrt"), "w") as f:
        f.write(pbrt(d))
    if "--files-only" in sys.argv:
        return
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    scene = mi.load_file(os.path.join(out, "smoke_grid.xml"), res=32)
    img = np.mean([np.asarray(mi.render(scene, spp=4096, seed=i + int(os.environ.get("SEED0", "0")))) for i in range(4)], axis=0)
    dest = os.path.join(out, "smoke_grid_mitsuba.exr")
    mi.Bitmap(img[..., :3].astype(np.float32)).write(dest)
    print("mean", img[..., :3].mean((0, 1)), "->", dest)


if __name__ == "__main__":
    main()
