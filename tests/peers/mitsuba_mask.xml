<!-- Cut-outs as Mitsuba 3 defines them (`mask`): a diffuse square cut out by an opacity map
     (opaque bars, holes, one half opaque) above a diffuse floor, both under a
     constant sky, so that the square's holes show the floor and the floor shows the
     square's shadow. bench/mitsuba_mask.py writes the map and renders this file (with volpath: Mitsuba's
     path integrator does not let shadow rays through masks). -->
<scene version="3.0.0">
  <default name="integrator" value="path"/>
  <integrator type="$integrator"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0, 2.2, 2.6" target="0, 0.2, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/><rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1, 1, 1"/></emitter>
  <shape type="rectangle">
    <transform name="to_world"><scale x="3" y="3"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.7"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="0.8" y="0.8"/><rotate x="1" angle="-70"/><translate y="0.6"/></transform>
    <bsdf type="mask">
      <texture type="bitmap" name="opacity"><string name="filename" value="mitsuba_mask_opacity.png"/><boolean name="raw" value="true"/></texture>
      <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.3, 0.2"/></bsdf></bsdf>
    </bsdf>
  </shape>
</scene>
