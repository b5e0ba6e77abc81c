<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T11:20:27.089419+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/work/main/networks/site_metered.nod.xml"/>
        <edge-files value="/work/main/networks/site_metered.edg.xml"/>
        <connection-files value="/work/main/networks/site_metered.con.xml"/>
    </input>

    <output>
        <precision value="4"/>
        <output-file value="/work/main/networks/site_metered.net.xml"/>
        <output.street-names value="false"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-internal-links value="true"/>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.5000" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.0000,0.0000" convBoundary="0.0000,-40.0000,2740.0000,0.0000" origBoundary="0.0000,-40.0000,2740.0000,0.0000" projParameter="!"/>

    <edge id="main_0000" from="n0" to="n1" priority="-1" length="100.0000">
        <lane id="main_0000_0" index="0" speed="33.3333" length="100.0000" shape="0.0000,-4.8000 100.0000,-4.8000"/>
        <lane id="main_0000_1" index="1" speed="33.3333" length="100.0000" shape="0.0000,-1.6000 100.0000,-1.6000"/>
    </edge>
    <edge id="main_0100" from="n1" to="n2" priority="-1" length="100.0000">
        <lane id="main_0100_0" index="0" speed="33.3333" length="100.0000" shape="100.0000,-4.8000 200.0000,-4.8000"/>
        <lane id="main_0100_1" index="1" speed="33.3333" length="100.0000" shape="100.0000,-1.6000 200.0000,-1.6000"/>
    </edge>
    <edge id="main_0200" from="n2" to="n3" priority="-1" length="100.0000">
        <lane id="main_0200_0" index="0" speed="33.3333" length="100.0000" shape="200.0000,-4.8000 300.0000,-4.8000"/>
        <lane id="main_0200_1" index="1" speed="33.3333" length="100.0000" shape="200.0000,-1.6000 300.0000,-1.6000"/>
    </edge>
    <edge id="main_0300" from="n3" to="n4" priority="-1" length="100.0000">
        <lane id="main_0300_0" index="0" speed="33.3333" length="100.0000" shape="300.0000,-4.8000 400.0000,-4.8000"/>
        <lane id="main_0300_1" index="1" speed="33.3333" length="100.0000" shape="300.0000,-1.6000 400.0000,-1.6000"/>
    </edge>
    <edge id="main_0400" from="n4" to="n5" priority="-1" length="100.0000">
        <lane id="main_0400_0" index="0" speed="33.3333" length="100.0000" shape="400.0000,-4.8000 500.0000,-4.8000"/>
        <lane id="main_0400_1" index="1" speed="33.3333" length="100.0000" shape="400.0000,-1.6000 500.0000,-1.6000"/>
    </edge>
    <edge id="main_0500" from="n5" to="n6" priority="-1" length="100.0000">
        <lane id="main_0500_0" index="0" speed="33.3333" length="100.0000" shape="500.0000,-4.8000 600.0000,-4.8000"/>
        <lane id="main_0500_1" index="1" speed="33.3333" length="100.0000" shape="500.0000,-1.6000 600.0000,-1.6000"/>
    </edge>
    <edge id="main_0600" from="n6" to="n7" priority="-1" length="100.0000">
        <lane id="main_0600_0" index="0" speed="33.3333" length="100.0000" shape="600.0000,-4.8000 700.0000,-4.8000"/>
        <lane id="main_0600_1" index="1" speed="33.3333" length="100.0000" shape="600.0000,-1.6000 700.0000,-1.6000"/>
    </edge>
    <edge id="main_0700" from="n7" to="n8" priority="-1" length="100.0000">
        <lane id="main_0700_0" index="0" speed="33.3333" length="100.0000" shape="700.0000,-4.8000 800.0000,-4.8000"/>
        <lane id="main_0700_1" index="1" speed="33.3333" length="100.0000" shape="700.0000,-1.6000 800.0000,-1.6000"/>
    </edge>
    <edge id="main_0800" from="n8" to="n9" priority="-1" length="100.0000">
        <lane id="main_0800_0" index="0" speed="33.3333" length="100.0000" shape="800.0000,-4.8000 900.0000,-4.8000"/>
        <lane id="main_0800_1" index="1" speed="33.3333" length="100.0000" shape="800.0000,-1.6000 900.0000,-1.6000"/>
    </edge>
    <edge id="main_0900" from="n9" to="n10" priority="-1" length="100.0000">
        <lane id="main_0900_0" index="0" speed="33.3333" length="100.0000" shape="900.0000,-4.8000 1000.0000,-4.8000"/>
        <lane id="main_0900_1" index="1" speed="33.3333" length="100.0000" shape="900.0000,-1.6000 1000.0000,-1.6000"/>
    </edge>
    <edge id="main_1000" from="n10" to="n11" priority="-1" length="100.0000">
        <lane id="main_1000_0" index="0" speed="33.3333" length="100.0000" shape="1000.0000,-4.8000 1100.0000,-4.8000"/>
        <lane id="main_1000_1" index="1" speed="33.3333" length="100.0000" shape="1000.0000,-1.6000 1100.0000,-1.6000"/>
    </edge>
    <edge id="main_1100" from="n11" to="n12" priority="-1" length="100.0000">
        <lane id="main_1100_0" index="0" speed="33.3333" length="100.0000" shape="1100.0000,-4.8000 1200.0000,-4.8000"/>
        <lane id="main_1100_1" index="1" speed="33.3333" length="100.0000" shape="1100.0000,-1.6000 1200.0000,-1.6000"/>
    </edge>
    <edge id="main_1200" from="n12" to="n13" priority="-1" length="100.0000">
        <lane id="main_1200_0" index="0" speed="33.3333" length="100.0000" shape="1200.0000,-4.8000 1300.0000,-4.8000"/>
        <lane id="main_1200_1" index="1" speed="33.3333" length="100.0000" shape="1200.0000,-1.6000 1300.0000,-1.6000"/>
    </edge>
    <edge id="main_1300" from="n13" to="n14" priority="-1" length="100.0000">
        <lane id="main_1300_0" index="0" speed="33.3333" length="100.0000" shape="1300.0000,-4.8000 1400.0000,-4.8000"/>
        <lane id="main_1300_1" index="1" speed="33.3333" length="100.0000" shape="1300.0000,-1.6000 1400.0000,-1.6000"/>
    </edge>
    <edge id="main_1400" from="n14" to="n15" priority="-1" length="100.0000">
        <lane id="main_1400_0" index="0" speed="33.3333" length="100.0000" shape="1400.0000,-4.8000 1500.0000,-4.8000"/>
        <lane id="main_1400_1" index="1" speed="33.3333" length="100.0000" shape="1400.0000,-1.6000 1500.0000,-1.6000"/>
    </edge>
    <edge id="main_1500" from="n15" to="n16" priority="-1" length="100.0000">
        <lane id="main_1500_0" index="0" speed="33.3333" length="100.0000" shape="1500.0000,-4.8000 1600.0000,-4.8000"/>
        <lane id="main_1500_1" index="1" speed="33.3333" length="100.0000" shape="1500.0000,-1.6000 1600.0000,-1.6000"/>
    </edge>
    <edge id="main_1600" from="n16" to="n17" priority="-1" length="100.0000">
        <lane id="main_1600_0" index="0" speed="33.3333" length="100.0000" shape="1600.0000,-4.8000 1700.0000,-4.8000"/>
        <lane id="main_1600_1" index="1" speed="33.3333" length="100.0000" shape="1600.0000,-1.6000 1700.0000,-1.6000"/>
    </edge>
    <edge id="main_1700" from="n17" to="n18" priority="-1" length="100.0000">
        <lane id="main_1700_0" index="0" speed="33.3333" length="100.0000" shape="1700.0000,-4.8000 1800.0000,-4.8000"/>
        <lane id="main_1700_1" index="1" speed="33.3333" length="100.0000" shape="1700.0000,-1.6000 1800.0000,-1.6000"/>
    </edge>
    <edge id="main_1800" from="n18" to="n19" priority="-1" length="100.0000">
        <lane id="main_1800_0" index="0" speed="33.3333" length="100.0000" shape="1800.0000,-4.8000 1900.0000,-4.8000"/>
        <lane id="main_1800_1" index="1" speed="33.3333" length="100.0000" shape="1800.0000,-1.6000 1900.0000,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_1900" from="n19" to="n20" priority="-1" length="100.0000">
        <lane id="main_1900_0" index="0" speed="33.3333" length="100.0000" shape="1900.0000,-4.8000 1998.4629,-4.8000"/>
        <lane id="main_1900_1" index="1" speed="33.3333" length="100.0000" shape="1900.0000,-1.6000 1998.4605,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_2000" from="n20" to="n21" priority="-1" length="100.0000">
        <lane id="main_2000_0" index="0" speed="33.3333" length="100.0000" acceleration="1" shape="2001.4593,-8.0000 2100.0000,-8.0000"/>
        <lane id="main_2000_1" index="1" speed="33.3333" length="100.0000" shape="2001.4593,-4.8000 2100.0000,-4.8000"/>
        <lane id="main_2000_2" index="2" speed="33.3333" length="100.0000" shape="2001.4593,-1.6000 2100.0000,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_2100" from="n21" to="n22" priority="-1" length="100.0000">
        <lane id="main_2100_0" index="0" speed="33.3333" length="100.0000" shape="2100.0000,-8.0000 2200.0000,-8.0000"/>
        <lane id="main_2100_1" index="1" speed="33.3333" length="100.0000" shape="2100.0000,-4.8000 2200.0000,-4.8000"/>
        <lane id="main_2100_2" index="2" speed="33.3333" length="100.0000" shape="2100.0000,-1.6000 2200.0000,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_2200" from="n22" to="n23" priority="-1" length="40.0000">
        <lane id="main_2200_0" index="0" speed="33.3333" length="40.0000" shape="2200.0000,-8.0000 2236.0000,-8.0000"/>
        <lane id="main_2200_1" index="1" speed="33.3333" length="40.0000" shape="2200.0000,-4.8000 2236.0000,-4.8000"/>
        <lane id="main_2200_2" index="2" speed="33.3333" length="40.0000" shape="2200.0000,-1.6000 2236.0000,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_2240" from="n23" to="n24" priority="-1" length="60.0000">
        <lane id="main_2240_0" index="0" speed="33.3333" length="60.0000" shape="2244.0000,-4.8000 2300.0000,-4.8000"/>
        <lane id="main_2240_1" index="1" speed="33.3333" length="60.0000" shape="2244.0000,-1.6000 2300.0000,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_2300" from="n24" to="n25" priority="-1" length="100.0000">
        <lane id="main_2300_0" index="0" speed="33.3333" length="100.0000" shape="2300.0000,-4.8000 2400.0000,-4.8000"/>
        <lane id="main_2300_1" index="1" speed="33.3333" length="100.0000" shape="2300.0000,-1.6000 2400.0000,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_2400" from="n25" to="n26" priority="-1" length="57.2000">
        <lane id="main_2400_0" index="0" speed="33.3333" length="57.2000" shape="2400.0000,-4.8000 2457.2000,-4.8000"/>
        <lane id="main_2400_1" index="1" speed="33.3333" length="57.2000" shape="2400.0000,-1.6000 2457.2000,-1.6000" changeRight="emergency authority"/>
    </edge>
    <edge id="main_2457" from="n26" to="n27" priority="-1" length="42.8000">
        <lane id="main_2457_0" index="0" speed="33.3333" length="42.8000" shape="2457.2000,-4.8000 2500.0000,-4.8000"/>
        <lane id="main_2457_1" index="1" speed="33.3333" length="42.8000" shape="2457.2000,-1.6000 2500.0000,-1.6000"/>
    </edge>
    <edge id="main_2500" from="n27" to="n28" priority="-1" length="100.0000">
        <lane id="main_2500_0" index="0" speed="33.3333" length="100.0000" shape="2500.0000,-4.8000 2600.0000,-4.8000"/>
        <lane id="main_2500_1" index="1" speed="33.3333" length="100.0000" shape="2500.0000,-1.6000 2600.0000,-1.6000"/>
    </edge>
    <edge id="main_2600" from="n28" to="n29" priority="-1" length="100.0000">
        <lane id="main_2600_0" index="0" speed="33.3333" length="100.0000" shape="2600.0000,-4.8000 2700.0000,-4.8000"/>
        <lane id="main_2600_1" index="1" speed="33.3333" length="100.0000" shape="2600.0000,-1.6000 2700.0000,-1.6000"/>
    </edge>
    <edge id="main_2700" from="n29" to="n30" priority="-1" length="40.0000">
        <lane id="main_2700_0" index="0" speed="33.3333" length="40.0000" shape="2700.0000,-4.8000 2740.0000,-4.8000"/>
        <lane id="main_2700_1" index="1" speed="33.3333" length="40.0000" shape="2700.0000,-1.6000 2740.0000,-1.6000"/>
    </edge>
    <edge id="ramp" from="ramp_start" to="meter" priority="-1" length="440.0000">
        <lane id="ramp_0" index="0" speed="16.6667" length="440.0000" shape="1300.0913,-41.5974 1740.0913,-16.4574"/>
    </edge>
    <edge id="ramp_meter" from="meter" to="n20" priority="-1" length="260.0000">
        <lane id="ramp_meter_0" index="0" speed="16.6667" length="260.0000" shape="1740.0913,-16.4574 1998.4606,-1.6906"/>
    </edge>

    <tlLogic id="meter" type="static" programID="0" offset="0">
        <phase duration="81" state="G"/>
        <phase duration="4"  state="y"/>
        <phase duration="5"  state="r"/>
    </tlLogic>

    <junction id="meter" type="traffic_light" x="1740.0000" y="-14.8600" incLanes="ramp_0" intLanes="" shape="1740.0000,-14.8600 1740.1826,-18.0548 1740.0000,-14.8600">
        <request index="0" response="0" foes="0"/>
    </junction>
    <junction id="n0" type="dead_end" x="0.0000" y="0.0000" incLanes="" intLanes="" shape="0.0000,0.0000 0.0000,-6.4000"/>
    <junction id="n1" type="priority" x="100.0000" y="0.0000" incLanes="main_0000_0 main_0000_1" intLanes="" shape="100.0000,0.0000 100.0000,-6.4000 100.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n10" type="priority" x="1000.0000" y="0.0000" incLanes="main_0900_0 main_0900_1" intLanes="" shape="1000.0000,0.0000 1000.0000,-6.4000 1000.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n11" type="priority" x="1100.0000" y="0.0000" incLanes="main_1000_0 main_1000_1" intLanes="" shape="1100.0000,0.0000 1100.0000,-6.4000 1100.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n12" type="priority" x="1200.0000" y="0.0000" incLanes="main_1100_0 main_1100_1" intLanes="" shape="1200.0000,0.0000 1200.0000,-6.4000 1200.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n13" type="priority" x="1300.0000" y="0.0000" incLanes="main_1200_0 main_1200_1" intLanes="" shape="1300.0000,0.0000 1300.0000,-6.4000 1300.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n14" type="priority" x="1400.0000" y="0.0000" incLanes="main_1300_0 main_1300_1" intLanes="" shape="1400.0000,0.0000 1400.0000,-6.4000 1400.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n15" type="priority" x="1500.0000" y="0.0000" incLanes="main_1400_0 main_1400_1" intLanes="" shape="1500.0000,0.0000 1500.0000,-6.4000 1500.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n16" type="priority" x="1600.0000" y="0.0000" incLanes="main_1500_0 main_1500_1" intLanes="" shape="1600.0000,0.0000 1600.0000,-6.4000 1600.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n17" type="priority" x="1700.0000" y="0.0000" incLanes="main_1600_0 main_1600_1" intLanes="" shape="1700.0000,0.0000 1700.0000,-6.4000 1700.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n18" type="priority" x="1800.0000" y="0.0000" incLanes="main_1700_0 main_1700_1" intLanes="" shape="1800.0000,0.0000 1800.0000,-6.4000 1800.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n19" type="priority" x="1900.0000" y="0.0000" incLanes="main_1800_0 main_1800_1" intLanes="" shape="1900.0000,0.0000 1900.0000,-6.4000 1900.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n2" type="priority" x="200.0000" y="0.0000" incLanes="main_0100_0 main_0100_1" intLanes="" shape="200.0000,0.0000 200.0000,-6.4000 200.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n20" type="priority" x="2000.0000" y="0.0000" incLanes="ramp_meter_0 main_1900_0 main_1900_1" intLanes="" shape="2001.4593,0.0000 2001.4593,-9.6000 1998.4618,-3.2931 1998.4593,0.0000">
        <request index="0" response="000" foes="000"/>
        <request index="1" response="000" foes="000"/>
        <request index="2" response="000" foes="000"/>
    </junction>
    <junction id="n21" type="priority" x="2100.0000" y="0.0000" incLanes="main_2000_0 main_2000_1 main_2000_2" intLanes="" shape="2100.0000,0.0000 2100.0000,-9.6000 2100.0000,0.0000">
        <request index="0" response="000" foes="000"/>
        <request index="1" response="000" foes="000"/>
        <request index="2" response="000" foes="000"/>
    </junction>
    <junction id="n22" type="priority" x="2200.0000" y="0.0000" incLanes="main_2100_0 main_2100_1 main_2100_2" intLanes="" shape="2200.0000,0.0000 2200.0000,-9.6000 2200.0000,0.0000">
        <request index="0" response="000" foes="000"/>
        <request index="1" response="000" foes="000"/>
        <request index="2" response="000" foes="000"/>
    </junction>
    <junction id="n23" type="priority" x="2240.0000" y="0.0000" incLanes="main_2200_0 main_2200_1 main_2200_2" intLanes="" shape="2244.0000,0.0000 2244.0000,-6.4000 2240.9686,-7.2296 2239.0314,-8.7704 2237.7893,-9.3630 2236.0000,-9.6000 2236.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n24" type="priority" x="2300.0000" y="0.0000" incLanes="main_2240_0 main_2240_1" intLanes="" shape="2300.0000,0.0000 2300.0000,-6.4000 2300.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n25" type="priority" x="2400.0000" y="0.0000" incLanes="main_2300_0 main_2300_1" intLanes="" shape="2400.0000,0.0000 2400.0000,-6.4000 2400.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n26" type="priority" x="2457.2000" y="0.0000" incLanes="main_2400_0 main_2400_1" intLanes="" shape="2457.2000,0.0000 2457.2000,-6.4000 2457.2000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n27" type="priority" x="2500.0000" y="0.0000" incLanes="main_2457_0 main_2457_1" intLanes="" shape="2500.0000,0.0000 2500.0000,-6.4000 2500.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n28" type="priority" x="2600.0000" y="0.0000" incLanes="main_2500_0 main_2500_1" intLanes="" shape="2600.0000,0.0000 2600.0000,-6.4000 2600.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n29" type="priority" x="2700.0000" y="0.0000" incLanes="main_2600_0 main_2600_1" intLanes="" shape="2700.0000,0.0000 2700.0000,-6.4000 2700.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n3" type="priority" x="300.0000" y="0.0000" incLanes="main_0200_0 main_0200_1" intLanes="" shape="300.0000,0.0000 300.0000,-6.4000 300.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n30" type="dead_end" x="2740.0000" y="0.0000" incLanes="main_2700_0 main_2700_1" intLanes="" shape="2740.0000,-6.4000 2740.0000,0.0000"/>
    <junction id="n4" type="priority" x="400.0000" y="0.0000" incLanes="main_0300_0 main_0300_1" intLanes="" shape="400.0000,0.0000 400.0000,-6.4000 400.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n5" type="priority" x="500.0000" y="0.0000" incLanes="main_0400_0 main_0400_1" intLanes="" shape="500.0000,0.0000 500.0000,-6.4000 500.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n6" type="priority" x="600.0000" y="0.0000" incLanes="main_0500_0 main_0500_1" intLanes="" shape="600.0000,0.0000 600.0000,-6.4000 600.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n7" type="priority" x="700.0000" y="0.0000" incLanes="main_0600_0 main_0600_1" intLanes="" shape="700.0000,0.0000 700.0000,-6.4000 700.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n8" type="priority" x="800.0000" y="0.0000" incLanes="main_0700_0 main_0700_1" intLanes="" shape="800.0000,0.0000 800.0000,-6.4000 800.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n9" type="priority" x="900.0000" y="0.0000" incLanes="main_0800_0 main_0800_1" intLanes="" shape="900.0000,0.0000 900.0000,-6.4000 900.0000,0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="ramp_start" type="dead_end" x="1300.0000" y="-40.0000" incLanes="" intLanes="" shape="1300.0000,-40.0000 1300.1825,-43.1948"/>

    <connection from="main_0000" to="main_0100" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0000" to="main_0100" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0100" to="main_0200" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0100" to="main_0200" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0200" to="main_0300" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0200" to="main_0300" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0300" to="main_0400" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0300" to="main_0400" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0400" to="main_0500" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0400" to="main_0500" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0500" to="main_0600" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0500" to="main_0600" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0600" to="main_0700" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0600" to="main_0700" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0700" to="main_0800" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0700" to="main_0800" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0800" to="main_0900" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0800" to="main_0900" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_0900" to="main_1000" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_0900" to="main_1000" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1000" to="main_1100" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1000" to="main_1100" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1100" to="main_1200" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1100" to="main_1200" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1200" to="main_1300" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1200" to="main_1300" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1300" to="main_1400" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1300" to="main_1400" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1400" to="main_1500" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1400" to="main_1500" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1500" to="main_1600" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1500" to="main_1600" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1600" to="main_1700" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1600" to="main_1700" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1700" to="main_1800" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1700" to="main_1800" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1800" to="main_1900" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_1800" to="main_1900" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_1900" to="main_2000" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from="main_1900" to="main_2000" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from="main_2000" to="main_2100" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2000" to="main_2100" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_2000" to="main_2100" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from="main_2100" to="main_2200" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2100" to="main_2200" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_2100" to="main_2200" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from="main_2200" to="main_2240" fromLane="1" toLane="0" dir="s" state="M"/>
    <connection from="main_2200" to="main_2240" fromLane="2" toLane="1" dir="s" state="M"/>
    <connection from="main_2240" to="main_2300" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2240" to="main_2300" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_2300" to="main_2400" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2300" to="main_2400" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_2400" to="main_2457" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2400" to="main_2457" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_2457" to="main_2500" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2457" to="main_2500" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_2500" to="main_2600" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2500" to="main_2600" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="main_2600" to="main_2700" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_2600" to="main_2700" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="ramp" to="ramp_meter" fromLane="0" toLane="0" tl="meter" linkIndex="0" dir="s" state="O"/>
    <connection from="ramp_meter" to="main_2000" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
