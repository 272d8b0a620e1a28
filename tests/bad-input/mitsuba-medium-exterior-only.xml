<scene version="3.0.0">
    <!-- Fog around a glass ball, but nothing bounds the fog: Prism keeps a medium inside the
         closed surface that bounds it (here it would have to be around the camera). -->
    <medium type="homogeneous" id="fog"><float name="sigma_t" value="0.1"/></medium>
    <shape type="sphere">
        <bsdf type="dielectric"/>
        <ref name="exterior" id="fog"/>
    </shape>
</scene>
