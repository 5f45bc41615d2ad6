#!/usr/bin/env bash
# make_keystore.sh: the SROS2 keystore of a formation (DDS Security, issue 20), with plain openssl.
#
#   usage: tools/make_keystore.sh FORMATION.yaml KEYSTORE_DIR [--days N] [--rogue] [--protect-discovery]
#
# One identity per node, its permissions derived from the formation's graph by
# `formation enclaves FORMATION.yaml` (formation_cli; every node's DDS topics to publish and
# subscribe): the world, the planner, each leader and follower, the recorder, an `/operator`
# (may publish goals, missions, obstacles). The formation's design fingerprint is written into
# every signed permissions document (`<!-- formation design_fingerprint: N -->`): an agent refuses
# a keystore made for another formation.
#
# Layout (as `ros2 security create_keystore` / `create_enclave`):
#   KEYSTORE/public/{identity_ca.cert.pem,permissions_ca.cert.pem}
#   KEYSTORE/private/{identity_ca.key.pem,permissions_ca.key.pem}
#   KEYSTORE/enclaves/governance.{xml,p7s}
#   KEYSTORE/enclaves/<namespace>/<node>/{cert.pem,key.pem,identity_ca.cert.pem,
#       permissions_ca.cert.pem,governance.p7s,permissions.xml,permissions.p7s}
# Governance: no unauthenticated participants, join access control, read and write access
# control on every topic, every topic's data encrypted (AES-GCM, per-writer keys). Discovery,
# liveliness, metadata and whole RTPS messages are NOT protected by default: with them
# (--protect-discovery: ENCRYPT, RTPS SIGN) rustdds 0.15.1 never completed the crypto-token
# exchange of some endpoint pairs of the 11-process example (world -> planner), so the lockstep
# run stalled at tick 1 (docs/DESIGN.md, "Security (issue 20)").
#
# What rustdds 0.15.1 accepts (docs/DESIGN.md, "Security (issue 20)"): ECDSA P-256 keys in
# PKCS#8 PEM (`openssl genpkey`), signed documents as detached multipart S/MIME
# (`openssl smime -sign -text`, no `-outform PEM`).
#
# --days N: validity of the certificates (default 3650). --rogue: also make `KEYSTORE/rogue/`,
# a second identity CA and an enclave `/operator` (the genuine one's permissions) signed by it and carrying it as its identity CA
# (a forged identity that starts; the formation's participants must refuse it, for the tests).
# FORMATION_BIN: the `formation` executable (default: target/debug/formation, else cargo run).
set -euo pipefail
die() { echo "make_keystore: $*" >&2; exit 2; }
[ $# -ge 2 ] || die "usage: make_keystore.sh FORMATION.yaml KEYSTORE_DIR [--days N] [--rogue]"
FORMATION=$1 KS=$2; shift 2
DAYS=3650 ROGUE=0 PROTECT=NONE RTPS=NONE
while [ $# -gt 0 ]; do
  case "$1" in
    --days) DAYS=${2:?--days needs N}; shift 2 ;;
    --rogue) ROGUE=1; shift ;;
    --protect-discovery) PROTECT=ENCRYPT RTPS=SIGN; shift ;;
    *) die "unknown option '$1'" ;;
  esac
done
command -v openssl >/dev/null || die "needs the openssl command"
ROOT=$(cd "$(dirname "$0")/.." && pwd)
[ -f "$FORMATION" ] || die "no formation file $FORMATION"
if [ -z "${FORMATION_BIN:-}" ]; then
  if [ -x "$ROOT/target/debug/formation" ]; then FORMATION_BIN=$ROOT/target/debug/formation
  else FORMATION_BIN="cargo run -q --manifest-path $ROOT/Cargo.toml -p formation_cli --"; fi
fi
SPEC=$($FORMATION_BIN enclaves "$FORMATION") || die "formation enclaves $FORMATION failed"
FP=$(sed -n 's/^fingerprint //p' <<<"$SPEC")
[ -n "$FP" ] || die "no fingerprint in the output of formation enclaves"

rm -rf "$KS"
mkdir -p "$KS/public" "$KS/private" "$KS/enclaves"
KS=$(cd "$KS" && pwd)
cd "$KS"
exec 3>/dev/null
q() { "$@" 2>&3 >&3; } # openssl is chatty

make_ca() { # subject keyout certout
  q openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$2"
  q openssl req -new -x509 -sha256 -key "$2" -out "$3" -days "$DAYS" -subj "$1" \
    -addext "basicConstraints=critical,CA:TRUE,pathlen:1"
}
make_ca "/CN=formation identity CA" private/identity_ca.key.pem public/identity_ca.cert.pem
make_ca "/CN=formation permissions CA" private/permissions_ca.key.pem public/permissions_ca.cert.pem

sign_smime() { # in out
  q openssl smime -sign -text -in "$1" -out "$2" -signer public/permissions_ca.cert.pem \
    -inkey private/permissions_ca.key.pem
}

rule() { # topic expression
  cat <<EOF
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$PROTECT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
EOF
}
{
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>$PROTECT</discovery_protection_kind>
      <liveliness_protection_kind>$PROTECT</liveliness_protection_kind>
      <rtps_protection_kind>$RTPS</rtps_protection_kind>
      <topic_access_rules>
EOF
  rule 'rt/*'; rule '*'
  cat <<EOF
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
} > enclaves/governance.xml
sign_smime enclaves/governance.xml enclaves/governance.p7s

NOT_BEFORE=$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 day')
NOT_AFTER=$(date -u +%Y-%m-%dT%H:%M:%S -d "+$DAYS days")
permissions_xml() { # enclave pubs subs (newline-separated)
  local name=$1 pubs=$2 subs=$3
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- formation design_fingerprint: $FP -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name</subject_name>
      <validity><not_before>$NOT_BEFORE</not_before><not_after>$NOT_AFTER</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
EOF
  for kind in publish subscribe; do
    local list=$pubs; [ $kind = subscribe ] && list=$subs
    [ -n "$list" ] || continue
    echo "        <$kind>"; echo "          <topics>"
    while read -r t; do [ -n "$t" ] && echo "            <topic>$t</topic>"; done <<<"$list"
    echo "          </topics>"; echo "        </$kind>"
  done
  cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
}

make_enclave() { # enclave pubs subs [ca_cert ca_key dir]
  local name=$1 cacert=${4:-public/identity_ca.cert.pem} cakey=${5:-private/identity_ca.key.pem}
  local d=${6:-enclaves$name}
  mkdir -p "$d"
  q openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$d/key.pem"
  q openssl req -new -sha256 -key "$d/key.pem" -subj "/CN=${name//\//\\/}" -out "$d/req.pem"
  q openssl x509 -req -sha256 -in "$d/req.pem" -CA "$cacert" -CAkey "$cakey" \
    -set_serial "0x$(openssl rand -hex 8)" -days "$DAYS" -out "$d/cert.pem" \
    -extfile <(printf 'basicConstraints=CA:FALSE\n')
  rm "$d/req.pem"
  cp "$cacert" "$d/identity_ca.cert.pem"
  cp public/permissions_ca.cert.pem "$d/permissions_ca.cert.pem"
  cp enclaves/governance.p7s "$d/governance.p7s"
  permissions_xml "$name" "$2" "$3" > "$d/permissions.xml"
  sign_smime "$d/permissions.xml" "$d/permissions.p7s"
}

n=0 name="" pubs="" subs=""
declare -A PUBS SUBS
flush() {
  if [ -n "$name" ]; then make_enclave "$name" "$pubs" "$subs"; n=$((n + 1)); PUBS[$name]=$pubs SUBS[$name]=$subs; fi
}
while read -r kind value; do
  case "$kind" in
    enclave) flush; name=$value pubs="" subs="" ;;
    publish) pubs+="$value"$'\n' ;;
    subscribe) subs+="$value"$'\n' ;;
  esac
done <<<"$SPEC"
flush
printf '%s\n' "$FP" > design_fingerprint

if [ "$ROGUE" = 1 ]; then # a forged /operator: same name and permissions, another identity CA
  mkdir -p rogue
  make_ca "/CN=formation identity CA" rogue/identity_ca.key.pem rogue/identity_ca.cert.pem
  make_enclave /operator "${PUBS[/operator]}" "${SUBS[/operator]}" \
    rogue/identity_ca.cert.pem rogue/identity_ca.key.pem rogue/enclaves/operator
fi
echo "make_keystore: $n enclaves in $KS (design fingerprint $FP, certificates valid $DAYS days)"
