<?xml version="1.0" encoding="UTF-8"?>
<ows:ExceptionReport xmlns:ows="http://www.opengis.net/ows/2.0" version="2.0.1">
  <ows:Exception exceptionCode="NoSuchCoverage" locator="coverageId"><ows:ExceptionText>no coverage dem</ows:ExceptionText></ows:Exception>
</ows:ExceptionReport>
