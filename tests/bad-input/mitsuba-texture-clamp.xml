<scene version="3.0.0">
    <!-- A bitmap texture with wrap_mode clamp: only repeat is read. -->
    <bsdf type="diffuse" id="wood">
        <texture type="bitmap" name="reflectance">
            <string name="filename" value="wood.png"/>
            <string name="wrap_mode" value="clamp"/>
        </texture>
    </bsdf>
</scene>
