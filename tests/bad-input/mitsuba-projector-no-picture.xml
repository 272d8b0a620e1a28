<scene version="3.0.0">
    <!-- A projector without the irradiance texture it throws. -->
    <emitter type="projector">
        <float name="fov" value="30"/>
    </emitter>
</scene>
