<scene version="3.0.0">
    <!-- Only the background: a 32 x 16 lat-long map of distinct colours, turned by to_world,
         seen by a wide camera. Rendered by Mitsuba 3 (scalar_rgb, mi.render, spp 64) into
         mitsuba_envmap_mitsuba.exr; see crates/trace/tests/mitsuba_envmap.rs. The map
         (mitsuba_envmap_map.exr, written with mi.Bitmap) holds at texel (x, y), centre (u, v),
         the colour (0.2 + 0.8 u, 0.2 + 0.8 (1 - v), 0.2 + 0.8 |sin 2 pi u|), doubled in the
         8 x 4 blocks where x / 8 + y / 4 is even. -->
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="120"/>
        <transform name="to_world">
            <lookat origin="0, 0, 0" target="1, 0.3, -0.6" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    </sensor>
    <emitter type="envmap">
        <string name="filename" value="mitsuba_envmap_map.exr"/>
        <float name="scale" value="1.5"/>
        <transform name="to_world">
            <rotate x="1" angle="20"/>
            <rotate y="1" angle="70"/>
        </transform>
    </emitter>
</scene>
