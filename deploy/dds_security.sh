#!/bin/sh
# Prints the <Security> element of a Cyclone DDS configuration for one participant of a PKI that
# deploy/make_pki.sh made: dds_security.sh DIR, where DIR holds the participant's cert.pem, key.pem and
# permissions.p7s and DIR/.. the CAs' identity_ca.pem and permissions_ca.pem, governance.p7s and, when
# present, crl.pem (the identity CA's revocation list, read when the participant starts). The plugins are
# Cyclone's (package libddsc0debian). Paths are printed as DIR gives them: make it absolute.
set -eu
dir=${1:?usage: dds_security.sh PARTICIPANT_DIR}
pki=$(dirname "$dir")
for file in "$dir/cert.pem" "$dir/key.pem" "$dir/permissions.p7s" "$pki/identity_ca.pem" "$pki/permissions_ca.pem" \
  "$pki/governance.p7s"; do
  [ -r "$file" ] || { echo "dds_security.sh: $file: missing or unreadable (deploy/make_pki.sh makes it)" >&2; exit 2; }
done
auth=$(dpkg -L libddsc0debian 2> /dev/null | grep -m 1 'libdds_security_auth.so$' || true)
[ -n "$auth" ] || { echo "dds_security.sh: Cyclone DDS's security plugins are not installed (libddsc0debian)" >&2; exit 2; }
plugins=$(dirname "$auth")
crl=
[ ! -r "$pki/crl.pem" ] || crl="
        <CRL>file:$pki/crl.pem</CRL>"
cat << XML
    <Security>
      <Authentication>
        <Library path="$plugins/libdds_security_auth.so" initFunction="init_authentication" finalizeFunction="finalize_authentication"/>
        <IdentityCA>file:$pki/identity_ca.pem</IdentityCA>
        <IdentityCertificate>file:$dir/cert.pem</IdentityCertificate>
        <PrivateKey>file:$dir/key.pem</PrivateKey>$crl
      </Authentication>
      <AccessControl>
        <Library path="$plugins/libdds_security_ac.so" initFunction="init_access_control" finalizeFunction="finalize_access_control"/>
        <PermissionsCA>file:$pki/permissions_ca.pem</PermissionsCA>
        <Governance>file:$pki/governance.p7s</Governance>
        <Permissions>file:$dir/permissions.p7s</Permissions>
      </AccessControl>
      <Cryptographic>
        <Library path="$plugins/libdds_security_crypto.so" initFunction="init_crypto" finalizeFunction="finalize_crypto"/>
      </Cryptographic>
    </Security>
XML
