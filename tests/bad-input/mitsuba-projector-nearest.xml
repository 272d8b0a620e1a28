<scene version="3.0.0">
    <!-- A projector whose bitmap asks for nearest filtering, which Prism's projector does not do. -->
    <emitter type="projector">
        <texture type="bitmap" name="irradiance">
            <string name="filename" value="light-3x2.pfm"/>
            <string name="filter_type" value="nearest"/>
        </texture>
    </emitter>
</scene>
