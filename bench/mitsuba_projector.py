"""The peer check of Prism's reading of Mitsuba 3's `projector` emitter: an 8 x 4 sRGB
picture of distinct colours (tests/peers/mitsuba_projector.png, written with mi.Bitmap from
uint8) thrown obliquely by a projector onto a grey wall, beside a point light so that the
wall is not black outside the picture. Renders tests/peers/mitsuba_projector.xml with
Mitsuba 3 (scalar_rgb, mi.render, spp 4096, direct light only) into
tests/peers/mitsuba_projector_mitsuba.exr; crates/trace/tests/mitsuba_projector.rs holds
Prism's render of the same file to it.

  /root/.prism-peers/bin/python bench/mitsuba_projector.py
"""
import os

import mitsuba as mi
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
out = os.path.join(here, "..", "tests", "peers")

XML = """<scene version="3.0.0">
    <!-- An 8 x 4 sRGB picture (mitsuba_projector.png) thrown by a projector from above
         right onto a grey wall, and a dim point light. Written and rendered by
         bench/mitsuba_projector.py into mitsuba_projector_mitsuba.exr; see
         crates/trace/tests/mitsuba_projector.rs. -->
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm">
            <integer name="width" value="64"/><integer name="height" value="48"/>
            <rfilter type="box"/>
        </film>
        <sampler type="independent"><integer name="sample_count" value="256"/></sampler>
    </sensor>
    <emitter type="projector">
        <float name="fov" value="35"/>
        <float name="scale" value="3"/>
        <transform name="to_world"><lookat origin="1.2, 0.8, 3" target="0, 0.1, 0" up="0, 1, 0"/></transform>
        <texture type="bitmap" name="irradiance"><string name="filename" value="mitsuba_projector.png"/></texture>
    </emitter>
    <emitter type="point">
        <point name="position" x="-2" y="1" z="2"/>
        <rgb name="intensity" value="0.5"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world"><scale x="3" y="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf>
    </shape>
</scene>
"""


def main():
    mi.set_variant("scalar_rgb")
    rng = np.random.default_rng(5)
    pic = rng.integers(20, 256, size=(4, 8, 3)).astype(np.uint8)
    pic[0, 0] = (255, 0, 0)
    pic[0, 7] = (0, 255, 0)
    pic[3, 0] = (0, 0, 255)
    mi.Bitmap(pic).write(os.path.join(out, "mitsuba_projector.png"))
    xml = os.path.join(out, "mitsuba_projector.xml")
    with open(xml, "w") as f:
        f.write(XML)
    img = mi.render(mi.load_file(xml), spp=4096)
    mi.Bitmap(img).write(os.path.join(out, "mitsuba_projector_mitsuba.exr"))
    print("mean", np.array(img).mean(axis=(0, 1)))


main()
