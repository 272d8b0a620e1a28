<scene version="3.0.0">
    <!-- The environment map this emitter names does not exist. -->
    <emitter type="envmap">
        <string name="filename" value="no-such-sky.exr"/>
    </emitter>
</scene>
