<?xml version="1.0" encoding="UTF-8"?>
<ows:ExceptionReport xmlns:ows="http://www.opengis.net/ows/1.1" version="2.0.0">
  <ows:Exception exceptionCode="InvalidParameterValue" locator="typename"><ows:ExceptionText>Feature type nosuch not found</ows:ExceptionText></ows:Exception>
</ows:ExceptionReport>
