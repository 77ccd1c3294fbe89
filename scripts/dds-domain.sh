# Sourced by the demo and the shell tests: claim_dds_domain [FIRST] sets dds_domain to a DDS domain (10 to 209)
# no other test, benchmark or demo on this machine uses now, trying FIRST (default from $$) and then the next
# ones. It holds /tmp/smnet-dds-domain-N.lock (flock; the files tests/testing/dds_domain.cc claims) on an open
# descriptor until this shell and its children exit.
# Call it in the script's own shell, not in $( ): a subshell would release the lock as it returns.
claim_dds_domain() {
  local start=$(( ${1:-$(( $$ % 200 + 10 ))} - 10 )) i
  for (( i = 0; i < 200; ++i )); do
    dds_domain=$(( (start + i) % 200 + 10 ))
    exec {dds_domain_fd}> "/tmp/smnet-dds-domain-$dds_domain.lock" || continue
    if flock -n "$dds_domain_fd"; then return 0; fi
    exec {dds_domain_fd}>&-
  done
  echo "no free DDS domain: all of /tmp/smnet-dds-domain-10.lock to -209.lock are locked" >&2
  return 1
}
