<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T13:35:13.808478+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="networks/examples/curved-ramp.nod.xml"/>
        <edge-files value="networks/examples/curved-ramp.edg.xml"/>
        <connection-files value="networks/examples/curved-ramp.con.xml"/>
    </input>

    <output>
        <output-file value="networks/examples/curved-ramp.net.xml"/>
    </output>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,318.31" convBoundary="0.00,0.00,2400.00,318.31" origBoundary="0.00,-318.31,2400.00,-0.00" projParameter="!"/>

    <edge id=":me_0" function="internal">
        <lane id=":me_0_0" index="0" speed="33.33" length="8.00" shape="1796.00,313.51 1804.00,313.51"/>
        <lane id=":me_0_1" index="1" speed="33.33" length="8.00" shape="1796.00,316.71 1804.00,316.71"/>
    </edge>
    <edge id=":n1_0" function="internal">
        <lane id=":n1_0_0" index="0" speed="33.33" length="0.10" shape="700.00,313.51 700.00,313.51"/>
        <lane id=":n1_0_1" index="1" speed="33.33" length="0.10" shape="700.00,316.71 700.00,316.71"/>
    </edge>
    <edge id=":n2_0" function="internal">
        <lane id=":n2_0_0" index="0" speed="6.51" length="8.82" shape="1501.16,304.89 1501.58,307.26 1502.65,308.96 1504.38,309.97 1506.76,310.31"/>
    </edge>
    <edge id=":n2_1" function="internal">
        <lane id=":n2_1_0" index="0" speed="33.33" length="10.84" shape="1495.92,313.51 1506.76,313.51"/>
        <lane id=":n2_1_1" index="1" speed="33.33" length="10.84" shape="1495.92,316.71 1506.76,316.71"/>
    </edge>

    <edge id="A0" from="n0" to="n1" priority="-1">
        <lane id="A0_0" index="0" speed="33.33" length="700.00" shape="0.00,313.51 700.00,313.51"/>
        <lane id="A0_1" index="1" speed="33.33" length="700.00" shape="0.00,316.71 700.00,316.71"/>
    </edge>
    <edge id="A1" from="n1" to="n2" priority="-1">
        <lane id="A1_0" index="0" speed="33.33" length="795.92" shape="700.00,313.51 1495.92,313.51"/>
        <lane id="A1_1" index="1" speed="33.33" length="795.92" shape="700.00,316.71 1495.92,316.71"/>
    </edge>
    <edge id="D" from="me" to="end" priority="-1">
        <lane id="D_0" index="0" speed="33.33" length="596.00" shape="1804.00,313.51 2400.00,313.51"/>
        <lane id="D_1" index="1" speed="33.33" length="596.00" shape="1804.00,316.71 2400.00,316.71"/>
    </edge>
    <edge id="M" from="n2" to="me" priority="-1">
        <lane id="M_0" index="0" speed="33.33" length="289.24" shape="1506.76,310.31 1796.00,310.31"/>
        <lane id="M_1" index="1" speed="33.33" length="289.24" shape="1506.76,313.51 1796.00,313.51"/>
        <lane id="M_2" index="2" speed="33.33" length="289.24" shape="1506.76,316.71 1796.00,316.71"/>
    </edge>
    <edge id="R" from="rs" to="n2" priority="-1" shape="1181.69,0.00 1202.51,0.68 1223.24,2.72 1243.79,6.12 1264.07,10.85 1284.01,16.89 1303.50,24.23 1322.47,32.83 1340.85,42.65 1358.53,53.65 1375.46,65.78 1391.57,78.99 1406.77,93.23 1421.01,108.43 1434.22,124.54 1446.36,141.47 1457.35,159.16 1467.17,177.53 1475.77,196.50 1483.11,215.99 1489.15,235.93 1493.88,256.21 1497.28,276.76 1499.32,297.49 1500.00,318.31">
        <lane id="R_0" index="0" speed="16.67" length="488.95" shape="1181.74,-1.60 1202.61,-0.92 1223.45,1.13 1244.10,4.55 1264.48,9.30 1284.52,15.37 1304.11,22.75 1323.18,31.39 1341.65,41.26 1359.42,52.32 1376.43,64.51 1392.63,77.79 1407.90,92.10 1422.21,107.37 1435.49,123.57 1447.69,140.58 1458.74,158.36 1468.61,176.82 1477.25,195.89 1484.63,215.48 1490.70,235.52 1495.45,255.90 1498.87,276.55 1500.92,297.39 1501.16,304.89"/>
    </edge>

    <junction id="end" type="dead_end" x="2400.00" y="318.31" incLanes="D_0 D_1" intLanes="" shape="2400.00,311.91 2400.00,318.31"/>
    <junction id="me" type="priority" x="1800.00" y="318.31" incLanes="M_0 M_1 M_2" intLanes=":me_0_0 :me_0_1" shape="1804.00,318.31 1804.00,311.91 1800.97,311.08 1799.03,309.54 1797.79,308.95 1796.00,308.71 1796.00,318.31">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="n0" type="dead_end" x="0.00" y="318.31" incLanes="" intLanes="" shape="0.00,318.31 0.00,311.91"/>
    <junction id="n1" type="priority" x="700.00" y="318.31" incLanes="A0_0 A0_1" intLanes=":n1_0_0 :n1_0_1" shape="700.00,318.31 700.00,311.91 700.00,318.31">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="n2" type="priority" x="1500.00" y="318.31" incLanes="R_0 A1_0 A1_1" intLanes=":n2_0_0 :n2_1_0 :n2_1_1" shape="1506.76,318.31 1506.76,308.71 1504.59,308.28 1503.82,307.74 1503.26,306.99 1502.91,306.02 1502.76,304.84 1499.56,304.95 1499.53,307.07 1499.26,308.81 1498.77,310.17 1498.05,311.14 1497.10,311.72 1495.92,311.91 1495.92,318.31">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="rs" type="dead_end" x="1181.69" y="0.00" incLanes="" intLanes="" shape="1181.69,0.00 1181.79,-3.20"/>

    <connection from="A0" to="A1" fromLane="0" toLane="0" via=":n1_0_0" dir="s" state="M"/>
    <connection from="A0" to="A1" fromLane="1" toLane="1" via=":n1_0_1" dir="s" state="M"/>
    <connection from="A1" to="M" fromLane="0" toLane="1" via=":n2_1_0" dir="s" state="M"/>
    <connection from="A1" to="M" fromLane="1" toLane="2" via=":n2_1_1" dir="s" state="M"/>
    <connection from="M" to="D" fromLane="1" toLane="0" via=":me_0_0" dir="s" state="M"/>
    <connection from="M" to="D" fromLane="2" toLane="1" via=":me_0_1" dir="s" state="M"/>
    <connection from="R" to="M" fromLane="0" toLane="0" via=":n2_0_0" dir="r" state="M"/>

    <connection from=":me_0" to="D" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":me_0" to="D" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n1_0" to="A1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n1_0" to="A1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n2_0" to="M" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":n2_1" to="M" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":n2_1" to="M" fromLane="1" toLane="2" dir="s" state="M"/>

</net>
