<!-- Bump and normal mapping as Mitsuba 3 defines them: two diffuse rectangles under a
     directional light, the left one bump mapped by a grey height map (ripples along u and
     v), the right one normal mapped by an RGB map of tilted normals (a dome and ripples).
     bench/mitsuba_bump.py writes both maps and renders this file with Mitsuba. -->
<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="2"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="60"/>
    <transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    <film type="hdrfilm"><integer name="width" value="96"/><integer name="height" value="48"/><rfilter type="box"/></film>
  </sensor>
  <emitter type="directional">
    <vector name="direction" x="0.5" y="-0.4" z="-1"/>
    <rgb name="irradiance" value="3, 3, 3"/>
  </emitter>
  <shape type="rectangle">
    <transform name="to_world"><translate x="-1.05"/></transform>
    <bsdf type="bumpmap">
      <texture type="bitmap"><string name="filename" value="mitsuba_bump_height.png"/><boolean name="raw" value="true"/></texture>
      <float name="scale" value="0.3"/>
      <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.8, 0.8"/></bsdf>
    </bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><translate x="1.05"/></transform>
    <bsdf type="normalmap">
      <texture type="bitmap" name="normalmap"><string name="filename" value="mitsuba_bump_normals.png"/><boolean name="raw" value="true"/></texture>
      <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.8, 0.8"/></bsdf>
    </bsdf>
  </shape>
</scene>
