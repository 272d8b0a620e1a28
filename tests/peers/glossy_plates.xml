<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="35"/>
    <transform name="to_world"><lookat origin="0, 2, 15" target="0, -1.5, 2.5" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    <film type="hdrfilm"><integer name="width" value="96"/><integer name="height" value="64"/><rfilter type="box"/></film>
  </sensor>
  <bsdf type="roughconductor" id="p1"><string name="distribution" value="ggx"/><float name="alpha" value="0.005"/><rgb name="eta" value="0.2, 0.92, 1.1"/><rgb name="k" value="3.91, 2.45, 2.14"/></bsdf>
  <bsdf type="roughconductor" id="p2"><string name="distribution" value="ggx"/><float name="alpha" value="0.02"/><rgb name="eta" value="0.2, 0.92, 1.1"/><rgb name="k" value="3.91, 2.45, 2.14"/></bsdf>
  <bsdf type="roughconductor" id="p3"><string name="distribution" value="ggx"/><float name="alpha" value="0.05"/><rgb name="eta" value="0.2, 0.92, 1.1"/><rgb name="k" value="3.91, 2.45, 2.14"/></bsdf>
  <bsdf type="roughconductor" id="p4"><string name="distribution" value="ggx"/><float name="alpha" value="0.1"/><rgb name="eta" value="0.2, 0.92, 1.1"/><rgb name="k" value="3.91, 2.45, 2.14"/></bsdf>
  <bsdf type="diffuse" id="wall"><rgb name="reflectance" value="0.4, 0.4, 0.4"/></bsdf>
  <shape type="rectangle"><transform name="to_world"><scale x="4" y="0.5" z="1"/><rotate x="1" angle="-100"/><translate x="0" y="-2.5" z="5.5"/></transform><ref id="p4"/></shape>
  <shape type="rectangle"><transform name="to_world"><scale x="4" y="0.5" z="1"/><rotate x="1" angle="-90"/><translate x="0" y="-2.8" z="4.3"/></transform><ref id="p3"/></shape>
  <shape type="rectangle"><transform name="to_world"><scale x="4" y="0.5" z="1"/><rotate x="1" angle="-80"/><translate x="0" y="-3.1" z="3.1"/></transform><ref id="p2"/></shape>
  <shape type="rectangle"><transform name="to_world"><scale x="4" y="0.5" z="1"/><rotate x="1" angle="-70"/><translate x="0" y="-3.4" z="1.9"/></transform><ref id="p1"/></shape>
  <shape type="rectangle"><transform name="to_world"><scale x="20" y="20" z="1"/><translate x="0" y="0" z="-4"/></transform><ref id="wall"/></shape>
  <shape type="sphere"><point name="center" x="-3" y="0.5" z="0"/><float name="radius" value="0.05"/><emitter type="area"><rgb name="radiance" value="400, 400, 400"/></emitter></shape>
  <shape type="sphere"><point name="center" x="-1" y="0.5" z="0"/><float name="radius" value="0.15"/><emitter type="area"><rgb name="radiance" value="44, 44, 44"/></emitter></shape>
  <shape type="sphere"><point name="center" x="1" y="0.5" z="0"/><float name="radius" value="0.4"/><emitter type="area"><rgb name="radiance" value="6.25, 6.25, 6.25"/></emitter></shape>
  <shape type="sphere"><point name="center" x="3" y="0.5" z="0"/><float name="radius" value="1.0"/><emitter type="area"><rgb name="radiance" value="1, 1, 1"/></emitter></shape>
</scene>
