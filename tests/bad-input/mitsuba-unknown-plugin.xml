<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="40"/>
    </sensor>
    <shape type="torus">
        <float name="radius" value="1"/>
    </shape>
</scene>
