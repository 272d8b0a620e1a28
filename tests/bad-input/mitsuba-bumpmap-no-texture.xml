<scene version="3.0.0">
    <!-- A bumpmap without its height texture. -->
    <bsdf type="bumpmap" id="b">
        <float name="scale" value="0.1"/>
        <bsdf type="diffuse"/>
    </bsdf>
</scene>
