<?xml version="1.0" encoding="UTF-8"?>
<wfs:FeatureCollection xmlns:wfs="http://www.opengis.net/wfs/2.0" xmlns:gml="http://www.opengis.net/gml/3.2"
    xmlns:ms="http://mapserver.gis.umn.edu/mapserver" numberMatched="2" numberReturned="2">
  <wfs:member>
    <ms:buildings gml:id="buildings.1">
      <ms:msGeometry>
        <gml:Polygon gml:id="buildings.1.1" srsName="urn:ogc:def:crs:EPSG::3946">
          <gml:exterior><gml:LinearRing><gml:posList srsDimension="2">1841000 5172000 1841020 5172000 1841020 5172015 1841000 5172015 1841000 5172000</gml:posList></gml:LinearRing></gml:exterior>
        </gml:Polygon>
      </ms:msGeometry>
      <ms:height>12.5</ms:height>
      <ms:name>Hall &amp; tower</ms:name>
    </ms:buildings>
  </wfs:member>
  <wfs:member>
    <ms:buildings gml:id="buildings.2">
      <ms:msGeometry><gml:Point gml:id="buildings.2.1" srsName="urn:ogc:def:crs:EPSG::3946"><gml:pos>1841050 5172050</gml:pos></gml:Point></ms:msGeometry>
      <ms:height>3</ms:height>
    </ms:buildings>
  </wfs:member>
</wfs:FeatureCollection>
