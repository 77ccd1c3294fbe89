#!/bin/sh
# The container's health check: healthy when the server's health sample is alive on the DDS domain
# (`smnet status` exits 0 only then), within 15 s.
set -eu
here=$(dirname "$0")
dds_config=${SMNET_DDS_CONFIG:-${TMPDIR:-/tmp}/smnet-cyclonedds-health.xml}
"$here/dds_config.sh" "${SMNET_DDS_INTERFACE:-lo}" "${SMNET_DDS_PEERS:-}" > "$dds_config"
exec "${SMNET_CLI:-smnet}" status --domain "${SMNET_DOMAIN:-0}" --config "$dds_config" --timeout 15 > /dev/null
