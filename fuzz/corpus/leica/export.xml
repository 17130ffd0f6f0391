<?xml version="1.0" encoding="UTF-8"?>
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" xmlns:hx="http://xml.hexagon.com/schema/HeXML-1.8" version="1.2">
  <CgPoints>
    <CgPoint name="STN1" timeStamp="2024-05-01T10:20:30">1200000.25 2600000.5 412.125</CgPoint>
    <CgPoint name="REF1">1200010 2600020 413</CgPoint>
    <CgPoint pntRef="REF1"/>
  </CgPoints>
  <Survey>
    <InstrumentSetup id="setup1" stationName="STN1" instrumentHeight="1.625">
      <InstrumentPoint pntRef="STN1"/>
      <Scan name="bow" startTime="2024-05-01T10:30:00.5Z" panorama="true" numberOfPoints="9">
        <DocFileRef name="bow.sdb" location="scans\sub"/>
      </Scan>
    </InstrumentSetup>
    <InstrumentSetup id="setup2" instrumentHeight="1.5">
      <InstrumentPoint>1200005 2600005 410</InstrumentPoint>
      <Scan name="stern" startTime="2024-05-01T12:30:00+02:00" colour="false">
        <DocFileRef name="stern.sdb" location="."/>
      </Scan>
    </InstrumentSetup>
  </Survey>
  <hx:HexagonLandXML>
    <hx:Point uniqueID="CP7" class="reference" timeStamp="2024-05-01T09:00:00Z">
      <hx:Coordinates><hx:Local><hx:Grid e="2600001.5" n="1200002.5" hghthO="410.75"/></hx:Local></hx:Coordinates>
    </hx:Point>
  </hx:HexagonLandXML>
</LandXML>
