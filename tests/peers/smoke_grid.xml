<!-- Written by bench/smoke_grid.py: a smoke grid (smoke_grid.vol) in a Cornell box. -->
<scene version="3.0.0">
  <default name="res" value="32"/>
  <default name="spp" value="64"/>
  <integrator type="volpath"><integer name="max_depth" value="8"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 1, 4.2" target="0, 1, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="tent"/></film>
  </sensor>
  <medium type="heterogeneous" id="smoke">
    <volume name="sigma_t" type="gridvolume">
      <string name="filename" value="smoke_grid.vol"/>
      <transform name="to_world"><scale value="1.2"/><translate value="-0.6, 0.2, -0.6"/></transform>
    </volume>
    <rgb name="albedo" value="0.9, 0.7, 0.5"/>
    <float name="scale" value="8.0"/>
    <phase type="hg"><float name="g" value="0.4"/></phase>
  </medium>
  <shape type="obj" id="floor"><string name="filename" value="smoke_grid_floor.obj"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.725, 0.71, 0.68"/></bsdf>
  </shape>
  <shape type="obj" id="ceiling"><string name="filename" value="smoke_grid_ceiling.obj"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.725, 0.71, 0.68"/></bsdf>
  </shape>
  <shape type="obj" id="back"><string name="filename" value="smoke_grid_back.obj"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.725, 0.71, 0.68"/></bsdf>
  </shape>
  <shape type="obj" id="left"><string name="filename" value="smoke_grid_left.obj"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.63, 0.065, 0.05"/></bsdf>
  </shape>
  <shape type="obj" id="right"><string name="filename" value="smoke_grid_right.obj"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.14, 0.45, 0.091"/></bsdf>
  </shape>
  <shape type="obj" id="light"><string name="filename" value="smoke_grid_light.obj"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
    <emitter type="area"><rgb name="radiance" value="15, 15, 15"/></emitter>
  </shape>
  <shape type="cube">
    <transform name="to_world"><scale value="0.6"/><translate value="0, 0.8, 0"/></transform>
    <bsdf type="null"/>
    <ref name="interior" id="smoke"/>
  </shape>
</scene>
