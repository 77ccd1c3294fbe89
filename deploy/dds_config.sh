#!/bin/sh
# Prints a Cyclone DDS configuration for one network interface: dds_config.sh INTERFACE [PEERS [SECURITY]]
# PEERS is a comma-separated list of host names or addresses for unicast discovery (for networks without
# multicast, and always on lo); without it, discovery uses multicast. Sizes as in configs/cyclonedds.xml.
# SECURITY, a participant's folder of a deploy/make_pki.sh PKI (absolute), turns DDS Security on with it.
set -eu
interface=$1
peers=${2:-}
security=${3:-}
here=$(dirname "$0")
security_xml=
if [ -n "$security" ]; then security_xml=$("$here/dds_security.sh" "$security"); fi
case "$interface" in
  *[!A-Za-z0-9_.-]*|"") echo "dds_config.sh: bad interface name '$interface'" >&2; exit 2 ;;
esac
if [ "$interface" = lo ] && [ -z "$peers" ]; then peers=127.0.0.1; fi
echo '<?xml version="1.0" encoding="UTF-8"?>'
echo '<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">'
echo "  <General><Interfaces><NetworkInterface name=\"$interface\"/></Interfaces>"
if [ -n "$peers" ]; then echo '    <AllowMulticast>false</AllowMulticast>'; fi
echo '    <MaxMessageSize>65500B</MaxMessageSize><FragmentSize>62000B</FragmentSize></General>'
if [ -n "$peers" ]; then
  echo '  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>31</MaxAutoParticipantIndex><Peers>'
  old_ifs=$IFS; IFS=,
  for peer in $peers; do
    case "$peer" in
      *[!A-Za-z0-9_.:-]*|"") echo "dds_config.sh: bad peer '$peer'" >&2; exit 2 ;;
    esac
    echo "    <Peer address=\"$peer\"/>"
  done
  IFS=$old_ifs
  echo '  </Peers></Discovery>'
fi
echo '  <Internal><SocketReceiveBufferSize min="default" max="4MiB"/><Watermarks><WhcHigh>64MiB</WhcHigh></Watermarks></Internal>'
if [ -n "$security_xml" ]; then echo "$security_xml"; fi
echo '</Domain></CycloneDDS>'
