<connections>
<connection from="A0" to="A1"/>
<connection from="A1" to="M" fromLane="0" toLane="1"/>
<connection from="A1" to="M" fromLane="1" toLane="2"/>
<connection from="R" to="M" fromLane="0" toLane="0"/>
<connection from="M" to="D" fromLane="1" toLane="0"/>
<connection from="M" to="D" fromLane="2" toLane="1"/>
</connections>
