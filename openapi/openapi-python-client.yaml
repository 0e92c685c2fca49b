# Configuration for generating a Python client with openapi-python-client:
#   openapi-python-client generate --path openapi/openapi.json \
#       --config openapi/openapi-python-client.yaml --output-path client
# (tests/test_generated_client.py does this and runs the client against the service.)
# The generator reads JSON (+json) and text/* answers itself; the XML and SVG renderings are
# read as bytes (File.payload), as their schema (type: string, format: binary) says.
project_name_override: uav-mission-planner-client
package_name_override: uav_mission_planner_client
content_type_overrides:
  application/gpx+xml: application/octet-stream
  application/vnd.google-earth.kml+xml: application/octet-stream
  image/svg+xml: application/octet-stream
