<?xml version="1.0" encoding="UTF-8"?>
<!-- Test export for leica_publisher.test: wall.sdb holds a 3 x 3 grid with colour
     (520-byte header, 23-byte records) 5 m east of setup s1, floor.sdb a 2 x 2
     grid without colour (504-byte header, 20-byte records) 1.5 m below setup s2. -->
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2"
         xmlns:hexml="http://xml.hexagon.com/schema/HeXML-1.8" version="1.2">
  <CgPoints>
    <CgPoint name="S1">1200000 2600000 400</CgPoint>
  </CgPoints>
  <Survey>
    <InstrumentSetup id="s1" stationName="S1" instrumentHeight="1.5">
      <InstrumentPoint pntRef="S1"/>
      <Scan name="wall" startTime="2024-05-01T10:30:00Z" colour="true" numberOfPoints="9">
        <DocFileRef name="wall.sdb" location="."/>
      </Scan>
    </InstrumentSetup>
    <InstrumentSetup id="s2" instrumentHeight="1.5">
      <InstrumentPoint>1200000 2600010 400</InstrumentPoint>
      <Scan name="floor" startTime="2024-05-01T11:00:00Z" colour="false">
        <DocFileRef name="floor.sdb" location="."/>
      </Scan>
    </InstrumentSetup>
  </Survey>
  <hexml:HexagonLandXML>
    <hexml:Point uniqueID="CP-1" class="reference">
      <hexml:Coordinates><hexml:Local>
        <hexml:Grid e="2600003.25" n="1200004.5" hghthO="402"/>
      </hexml:Local></hexml:Coordinates>
    </hexml:Point>
  </hexml:HexagonLandXML>
</LandXML>
