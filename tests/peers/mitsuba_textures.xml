<scene version="3.0.0">
    <!-- Texture orientation: a 4 x 2 sRGB PNG of eight distinct colours (mitsuba_textures.png,
         written with mi.Bitmap from uint8) and a checkerboard with to_uv scale 2 on two
         rectangles under a white constant sky (radiance = albedo). Rendered by Mitsuba 3
         (scalar_rgb, mi.render, spp 256) into mitsuba_textures_mitsuba.exr; see
         crates/trace/tests/mitsuba_textures.rs. -->
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm">
            <integer name="width" value="32"/><integer name="height" value="16"/>
            <rfilter type="box"/>
        </film>
        <sampler type="independent"><integer name="sample_count" value="256"/></sampler>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
    <shape type="rectangle">
        <transform name="to_world"><translate x="-1.1"/></transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="mitsuba_textures.png"/></texture>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><translate x="1.1"/></transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.9, 0.1, 0.1"/>
                <rgb name="color1" value="0.1, 0.1, 0.9"/>
                <transform name="to_uv"><scale x="2" y="2"/></transform>
            </texture>
        </bsdf>
    </shape>
</scene>
