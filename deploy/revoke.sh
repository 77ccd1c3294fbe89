#!/usr/bin/env bash
# Revokes clients of a PKI that deploy/make_pki.sh made: each NAME's certificate goes on the identity CA's
# revocation list, OUT/crl.pem, which every participant's configuration names. A participant reads the
# list when it starts, so restart the server (the container: restart it with the same mounted OUT) for
# the revocation to take effect; from then on the server refuses to authenticate the revoked client.
# Usage: deploy/revoke.sh OUT NAME...   (run from the repository root)
set -euo pipefail
out=${1:?usage: deploy/revoke.sh OUT NAME...}
shift
[[ $# -gt 0 ]] || { echo "revoke: name at least one client" >&2; exit 2; }
db=$out/private/identity_db
[[ -f $db/ca.cnf ]] || { echo "revoke: $out: no identity CA database (make it with deploy/make_pki.sh)" >&2; exit 2; }
for name in "$@"; do
  [[ $name != server ]] || { echo "revoke: 'server' is the server; make a new PKI to replace its identity" >&2; exit 2; }
  cert=$out/$name/cert.pem
  [[ -f $cert ]] || { echo "revoke: $cert: missing: '$name' is not a client of $out" >&2; exit 2; }
  if ! log=$(openssl ca -batch -config "$db/ca.cnf" -cert "$out/identity_ca.pem" -keyfile "$out/private/identity_ca.key" \
    -revoke "$cert" 2>&1); then
    [[ $log == *"Already revoked"* ]] || { echo "$log" >&2; exit 1; }
  fi
done
openssl ca -batch -config "$db/ca.cnf" -cert "$out/identity_ca.pem" -keyfile "$out/private/identity_ca.key" \
  -gencrl -out "$out/crl.pem.new" 2> /dev/null
mv "$out/crl.pem.new" "$out/crl.pem"
echo "revoke: $out/crl.pem lists $(openssl crl -in "$out/crl.pem" -noout -text | grep -c 'Serial Number') revoked certificate(s); restart the server to apply it"
