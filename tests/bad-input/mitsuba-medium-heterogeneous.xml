<scene version="3.0.0">
    <!-- A heterogeneous medium whose grid file is missing. -->
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="sigma_t"><string name="filename" value="smoke.vol"/></volume>
    </medium>
</scene>
