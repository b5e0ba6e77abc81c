<nodes>
<node id="n0" x="0.00" y="0"/>
<node id="n1" x="700.00" y="0"/>
<node id="n2" x="1500.00" y="0"/>
<node id="me" x="1800.00" y="0"/>
<node id="end" x="2400.00" y="0"/>
<node id="rs" x="1181.69" y="-318.31"/>
</nodes>
