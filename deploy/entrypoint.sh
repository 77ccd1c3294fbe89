#!/bin/sh
# The container's entry point: writes the Cyclone DDS configuration for the container's network
# (dds_config.sh) and replaces itself with smnet-server, so that `docker stop` (SIGTERM) reaches the server.
# Environment: SMNET_CONFIG, SMNET_DATA_DIR, SMNET_DOMAIN, SMNET_DDS_INTERFACE, SMNET_DDS_PEERS,
# SMNET_DDS_SECURITY, SMNET_HTTP_PORT, SMNET_HTTP_ADDRESS (see deploy/README.md).
set -eu
here=$(dirname "$0")
dds_config=${SMNET_DDS_CONFIG:-${TMPDIR:-/tmp}/smnet-cyclonedds-$$.xml}
"$here/dds_config.sh" "${SMNET_DDS_INTERFACE:-lo}" "${SMNET_DDS_PEERS:-}" "${SMNET_DDS_SECURITY:-}" > "$dds_config"
exec "${SMNET_SERVER:-smnet-server}" --config "${SMNET_CONFIG:-configs/server.yaml}" \
  --data-dir "${SMNET_DATA_DIR:-var/smnet}" --domain "${SMNET_DOMAIN:-0}" --dds-config "$dds_config" \
  --http-port "${SMNET_HTTP_PORT:-0}" --http-address "${SMNET_HTTP_ADDRESS:-127.0.0.1}"
