#!/usr/bin/env bash
# Makes the certificates and signed documents that DDS Security needs for one smnet deployment
# (deploy/README.md, "Security"): an identity CA and a permissions CA (ECDSA P-256, self-signed), a
# certificate and key for the server and for each named client, the governance document and each
# participant's permissions document, signed by the permissions CA (S/MIME, as DDS Security requires), the
# identity CA's revocation list, and for each participant a Cyclone DDS configuration:
# configs/cyclonedds.xml with the <Security> section of deploy/dds_security.sh, which names its files.
#
#   OUT/identity_ca.pem, permissions_ca.pem    the CAs' certificates (their keys and the identity CA's
#                                              database: OUT/private/)
#   OUT/crl.pem                                the identity CA's revoked certificates (deploy/revoke.sh)
#   OUT/governance.p7s                         signed governance (governance.xml beside it, for reading)
#   OUT/<name>/cert.pem, key.pem               a participant's identity ("server" and each client)
#   OUT/<name>/permissions.p7s                 its signed permissions (permissions.xml beside it)
#   OUT/<name>/cyclonedds.xml                  --dds-config for smnet-server, --config for smnet
#
# Permissions, by DDS partition (proto/partitions.h): only the server may write TourStatus, ChangeReport,
# ObjectQueryReply and ServerHealth and read the uploads and queries. A client is named with the
# environments it may use:
#   NAME                        upload to and read every environment (an operator)
#   NAME:upload=a,b:read=c      upload to a and b (which it may also read), read c; either part may be left out
# Reading an environment is reading its statuses and reports and querying it; a client's query replies
# come in its own partition client.NAME, so `smnet query` must be given --client NAME.
# Run again on the same OUT, it keeps the CAs, the governance and the server's identity and adds or renews
# the clients named (a renewed client's old certificate stays valid until revoked). DAYS (default 365) is
# how long the new identities and permissions stay valid; 0 makes ones that have already expired (for
# tests).
# Usage: [DAYS=N] deploy/make_pki.sh OUT CLIENT...   (run from the repository root)
set -euo pipefail
out=${1:?usage: deploy/make_pki.sh OUT CLIENT...}
shift
[[ $# -gt 0 ]] || { echo "make_pki: name at least one client" >&2; exit 2; }
days=${DAYS:-365}
[[ $days =~ ^[0-9]+$ ]] || { echo "make_pki: DAYS must be a whole number of days, not '$days'" >&2; exit 2; }
name_re='[A-Za-z0-9_-][A-Za-z0-9_.-]{0,63}'  # IsValidName (common/ids.h)
for spec in "$@"; do
  [[ $spec =~ ^$name_re(:(upload|read)=$name_re(,$name_re)*)*$ ]] ||
    { echo "make_pki: '$spec' is not NAME[:upload=ENV,...][:read=ENV,...] (names: [A-Za-z0-9_.-], 1-64, not starting with '.')" >&2; exit 2; }
  [[ ${spec%%:*} != server ]] || { echo "make_pki: 'server' is the server's name, not a client's" >&2; exit 2; }
done
base_config=${SMNET_DDS_BASE_CONFIG:-configs/cyclonedds.xml}
[[ -f $base_config ]] || { echo "make_pki: $base_config: missing (the configuration the secure ones extend)" >&2; exit 2; }

mkdir -p "$out/private/identity_db"
chmod 700 "$out/private"
out=$(cd "$out" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# A validity window as openssl and the permissions document write it.
now=$(date -u +%s)
if [[ $days == 0 ]]; then start=$(( now - 2 * 86400 )); end=$(( now - 86400 )); else start=$(( now - 3600 )); end=$(( now + days * 86400 )); fi
openssl_time() { date -u -d "@$1" +%Y%m%d%H%M%SZ; }
xml_time() { date -u -d "@$1" +%Y-%m-%dT%H:%M:%S; }

new_ca() {  # NAME SUBJECT
  openssl ecparam -name prime256v1 -genkey -noout -out "$out/private/$1.key" 2> /dev/null
  openssl req -new -x509 -key "$out/private/$1.key" -subj "$2" -days 3650 -sha256 -out "$out/$1.pem"
}
[[ -f $out/identity_ca.pem ]] || new_ca identity_ca "/O=smnet/CN=smnet identity CA"
[[ -f $out/permissions_ca.pem ]] || new_ca permissions_ca "/O=smnet/CN=smnet permissions CA"

sign() {  # IN OUT: S/MIME, signed by the permissions CA
  openssl smime -sign -text -in "$1" -out "$2" -signer "$out/permissions_ca.pem" -inkey "$out/private/permissions_ca.key"
}

topic_rule() {  # the protection of every smnet topic
  cat << 'EOF'
        <topic_rule>
          <topic_expression>smnet/*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
EOF
}
[[ -f $out/governance.xml ]] || cat > "$out/governance.xml" << EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- smnet's DDS Security governance (deploy/make_pki.sh): no unauthenticated participant, discovery and
     liveliness encrypted, every smnet topic under read and write access control, its samples encrypted and
     its submessages signed. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
$(topic_rule)
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
[[ -f $out/governance.p7s ]] || sign "$out/governance.xml" "$out/governance.p7s"

# The identity CA signs participants' certificates with openssl ca, which takes explicit validity dates and
# keeps the database that revocation (deploy/revoke.sh) and the revocation list need.
db=$out/private/identity_db
cat > "$db/ca.cnf" << EOF
[ ca ]
default_ca = identity
[ identity ]
database = $db/index.txt
new_certs_dir = $db
serial = $db/serial
crlnumber = $db/crlnumber
default_crl_days = 3650
default_md = sha256
policy = names
x509_extensions = participant
unique_subject = no
[ names ]
organizationName = optional
commonName = supplied
[ participant ]
basicConstraints = CA:FALSE
keyUsage = digitalSignature, keyAgreement
EOF
[[ -f $db/index.txt ]] || : > "$db/index.txt"
[[ -f $db/serial ]] || openssl rand -hex 16 > "$db/serial"
[[ -f $db/crlnumber ]] || echo 01 > "$db/crlnumber"
[[ -f $out/crl.pem ]] || openssl ca -batch -config "$db/ca.cnf" -cert "$out/identity_ca.pem" \
  -keyfile "$out/private/identity_ca.key" -gencrl -out "$out/crl.pem" 2> /dev/null

rule() {  # publish|subscribe "TOPIC..." PARTITION...: one rule; no PARTITION: the default partition only
  local kind=$1 topics=$2
  shift 2
  echo "        <$kind>"
  echo "          <topics>"
  for topic in $topics; do echo "            <topic>smnet/$topic</topic>"; done
  echo "          </topics>"
  if [[ $# -gt 0 ]]; then
    echo "          <partitions>"
    for partition in "$@"; do echo "            <partition>$partition</partition>"; done
    echo "          </partitions>"
  fi
  echo "        </$kind>"
}
env_partitions() {  # ENV,ENV,... or "*": the partitions of those environments
  local list=$1 env
  if [[ $list == "*" ]]; then echo "env.*"; return; fi
  IFS=, read -ra envs <<< "$list"
  for env in "${envs[@]}"; do echo "env.$env"; done | sort -u
}
participant() {  # NAME UPLOAD READ: UPLOAD and READ are ENV,ENV,..., "*" for every one, or empty
  local name=$1 upload=$2 read=$3 dir=$out/$1 subject="/O=smnet/CN=$1"
  mkdir -p "$dir"
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/key.pem" 2> /dev/null
  chmod 600 "$dir/key.pem"
  openssl req -new -key "$dir/key.pem" -subj "$subject" -out "$work/$name.csr"
  openssl ca -batch -config "$db/ca.cnf" -cert "$out/identity_ca.pem" -keyfile "$out/private/identity_ca.key" \
    -in "$work/$name.csr" -out "$dir/cert.pem" -startdate "$(openssl_time "$start")" -enddate "$(openssl_time "$end")" \
    -notext 2> "$work/ca.log" || { cat "$work/ca.log" >&2; exit 1; }
  # The subject as the permissions document names it (RFC 2253, as Cyclone reads it from the certificate).
  local subject_name
  subject_name=$(openssl x509 -in "$dir/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  local rules
  if [[ $name == server ]]; then
    rules=$(rule publish "TourStatus ChangeReport" "env.*"; rule publish ObjectQueryReply "client.*"
      rule publish ServerHealth; rule subscribe "TourChunk TourCommit ObjectQuery" "env.*")
  else
    # Uploading an environment needs its statuses and reports, so it may also be read.
    local readable uploadable
    uploadable=$( [[ -z $upload ]] || env_partitions "$upload")
    readable=$( { [[ -z $upload ]] || env_partitions "$upload"; [[ -z $read ]] || env_partitions "$read"; } | sort -u)
    [[ $readable != *"env.*"* ]] || readable="env.*"
    rules=$(
      # shellcheck disable=SC2086
      [[ -z $uploadable ]] || rule publish "TourChunk TourCommit" $uploadable
      # shellcheck disable=SC2086
      [[ -z $readable ]] || { rule publish ObjectQuery $readable "client.$name"; rule subscribe "TourStatus ChangeReport" $readable; }
      rule subscribe ObjectQueryReply "client.$name"
      rule subscribe ServerHealth)
  fi
  cat > "$dir/permissions.xml" << EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- What $name may do on smnet's DDS domains (deploy/make_pki.sh). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>$subject_name</subject_name>
      <validity><not_before>$(xml_time "$start")</not_before><not_after>$(xml_time "$end")</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
$rules
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
  local security
  security=$(sh deploy/dds_security.sh "$dir")
  awk -v security="$security" '/<\/Domain>/ { print security } { print }' "$base_config" > "$dir/cyclonedds.xml"
}
# The server keeps its identity when clients are added later.
[[ -f $out/server/cert.pem ]] || participant server "" ""
for spec in "$@"; do
  name=${spec%%:*} upload= read=
  [[ $spec == *:* ]] || upload="*"
  IFS=: read -ra parts <<< "${spec#"$name"}"
  for part in "${parts[@]}"; do
    case $part in
      upload=*) upload=${upload:+$upload,}${part#upload=} ;;
      read=*) read=${read:+$read,}${part#read=} ;;
    esac
  done
  participant "$name" "$upload" "$read"
done
echo "make_pki: $out: the CAs, the governance, the server's and $# client(s)' certificates, permissions and configurations"
