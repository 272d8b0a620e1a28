<scene version="3.0.0">
    <!-- A blendbsdf needs two nested BSDFs; this one has one. -->
    <bsdf type="blendbsdf" id="blend">
        <float name="weight" value="0.5"/>
        <bsdf type="diffuse   >"/
 </bsdf>
</scene>
