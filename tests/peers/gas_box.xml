<!-- Bitterli's volumetric-caustic (../shared/data/scenes/bitterli_volumetric_caustic, its
     pbrt-v4 file) without its glass ball, written as a Mitsuba 3 scene: a Cornell box filled
     with a white gas (sigma_s = 1, no absorption) behind an index-matched front wall, and a
     5 x 4 mm light under the ceiling. Depth 8 (pbrt's maxdepth 7), tent filter. Without the
     ball no light reaches the gas through glass, so a path tracer converges on it (with the
     ball, rare paths that refract into the light make even 16,000 spp means differ by 12%).
     bench/mitsuba_gas_box.py renders it with Mitsuba's volpath. -->
<scene version="3.0.0">
  <default name="res" value="32"/>
  <default name="spp" value="64"/>
  <integrator type="volpath"><integer name="max_depth" value="8"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="19.5"/>
    <transform name="to_world"><lookat origin="0, 1, 7" target="0, 1, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="tent"/></film>
  </sensor>
  <medium type="homogeneous" id="gas">
    <float name="sigma_t" value="1"/>
    <float name="albedo" value="1"/>
    <phase type="isotropic"/>
  </medium>
  <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.725, 0.71, 0.68"/></bsdf>
  <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.63, 0.065, 0.05"/></bsdf>
  <bsdf type="diffuse" id="green"><rgb name="reflectance" value="0.14, 0.45, 0.091"/></bsdf>
  <bsdf type="diffuse" id="black"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
  <shape type="rectangle" id="floor"><transform name="to_world"><rotate x="1" angle="-90"/></transform><ref id="white"/></shape>
  <shape type="rectangle" id="ceiling"><transform name="to_world"><rotate x="1" angle="90"/><translate y="2"/></transform><ref id="white"/></shape>
  <shape type="rectangle" id="back"><transform name="to_world"><translate y="1" z="-1"/></transform><ref id="white"/></shape>
  <shape type="rectangle" id="left"><transform name="to_world"><rotate y="1" angle="90"/><translate x="-1" y="1"/></transform><ref id="red"/></shape>
  <shape type="rectangle" id="right"><transform name="to_world"><rotate y="1" angle="-90"/><translate x="1" y="1"/></transform><ref id="green"/></shape>
  <shape type="rectangle" id="front">
    <transform name="to_world"><translate y="1" z="1"/></transform>
    <bsdf type="null"/>
    <ref name="interior" id="gas"/>
  </shape>
  <shape type="rectangle" id="light">
    <transform name="to_world"><scale x="0.0025" y="0.002"/><rotate x="1" angle="90"/><translate x="-0.005" y="1.98" z="-0.03"/></transform>
    <ref id="black"/>
    <ref name="exterior" id="gas"/>
    <emitter type="area"><rgb name="radiance" value="541126.75, 381971.8, 127323.94"/></emitter>
  </shape>
</scene>
