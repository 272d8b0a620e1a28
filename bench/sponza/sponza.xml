<?xml version="1.0" encoding="utf-8"?>
<!-- Sponza (Dabrovic) for the path tracers' speed comparison (bench/sponza_vs_mitsuba.sh):
     every surface one grey diffuse BSDF, under a constant sky plus a sun, depth 8, 256 x 256.
     Mitsuba 3 and Prism both load this file. -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="8"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="70"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="-12, 2.5, 0" target="4, 5.5, 0.5" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="16"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="256"/>
            <integer name="height" value="256"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>
    <bsdf type="diffuse" id="grey">
        <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
    </bsdf>
    <shape type="obj">
        <string name="filename" value="../../../shared/data/meshes/sponza_dabrovic/sponza.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="grey"/>
    </shape>
    <emitter type="constant">
        <rgb name="radiance" value="0.6, 0.7, 0.9"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0.35, -1, 0.2"/>
        <rgb name="irradiance" value="6, 5.6, 5"/>
    </emitter>
</scene>
