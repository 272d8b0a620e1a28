<scene version="3.0.0">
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
