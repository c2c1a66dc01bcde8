#!/usr/bin/env bash
# Makes the DDS Security credentials of a Harrier deployment (OMG DDS Security 1.1 as
# Fast DDS implements it: PKI-DH authentication, Access-Permissions, AES-GCM-GMAC):
#
#   deploy/security_setup.sh DIR [options] [NAME=ROLE ...]
#
#   DIR/ca.pem                        the identity CA: it issues the identities
#   DIR/crl.pem                       its revocation list (--revoke), signed by it
#   DIR/permissions_ca.pem            the permissions authority: it signs governance and
#                                     permissions and issues no identity, so no identity's
#                                     key can sign a document any participant accepts
#   DIR/private/ca.key, permissions_ca.key   their keys: keep them off the flight hosts
#   DIR/governance.xml, .p7s          every domain: no unauthenticated participant, join
#                                     access control, discovery, liveliness, metadata and
#                                     data of every topic encrypted
#   DIR/identities/NAME/cert.pem      NAME's certificate, subject CN=NAME,O=Harrier,C=US
#   DIR/identities/NAME/key.pem       its private key (mode 600)
#   DIR/identities/NAME/permissions.xml, .p7s   what NAME may publish and subscribe
#
# A process run with `--security DIR` takes the identity of its participant name
# (--name, or --identity NAME). Without NAME=ROLE arguments every identity of the standard
# deployments is made (README "Secure deployment"). Run again on the same DIR, the CA is
# kept and the named identities are made anew, so identities can be added later.
#
# Roles (permissions follow the data flow and nothing more):
#   io_bridge  publishes measurement, truth; subscribes command
#   estimator  publishes state; subscribes measurement, command, customization,
#              customization_in_force, planner_status
#   planner    publishes trajectory, planner_status, customization_in_force; subscribes
#              state, mission, customization, customization_in_force
#   tracker    publishes command; subscribes state, trajectory, mission, customization,
#              customization_in_force, planner_status (it arms the plant once the planners
#              are ready)
#   console    publishes mission, customization; subscribes planner_status, customization,
#              customization_in_force, mission (its ids number above the vehicle's)
#   launch     the launcher's monitor: publishes mission, clock_ping; subscribes truth,
#              state, command, trajectory, planner_status, clock_pong
#   latency    harrier_latency: publishes clock_ping; subscribes what launch does
#   clock      a host launcher's clock responder: publishes clock_pong; subscribes clock_ping
#   recorder   subscribes every harrier/ topic (flight and replay domains), publishes nothing
#   replayer   publishes the recorded topics, in the replay domains only
#
# Options:
#   --hosts "H1 H2 ..."       also a clock_H identity (role clock) per deployment host
#   --flight-domains LO-HI    domains of the flight roles (default 0-229)
#   --replay-domains LO-HI    domains of the replayer (default 230-232)
#   --days N                  validity of certificates and grants (default 365)
#   --start YYYYMMDDHHMMSSZ   certificates valid from (default now), with
#   --end YYYYMMDDHHMMSSZ     certificates valid until (default now + --days)
#   --new-ca                  make new CAs even if DIR has them (replaces every file)
#   --revoke NAME             revoke NAME's certificate (repeatable): crl.pem lists it, and
#                             every participant that has the new crl.pem refuses it; alone,
#                             no identity is made
# Needs openssl (Debian's, 3.x).
set -euo pipefail

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }
die() { echo "security_setup: $*" >&2; exit 2; }

[ $# -ge 1 ] || { usage >&2; exit 2; }
case "$1" in -h|--help) usage; exit 0 ;; esac
dir="$1"; shift
hosts=""; flight="0-229"; replay="230-232"; days=365; start=""; end=""; new_ca=0
pairs=(); revoke=()
while [ $# -gt 0 ]; do
  case "$1" in
    --hosts) hosts="$2"; shift 2 ;;
    --flight-domains) flight="$2"; shift 2 ;;
    --replay-domains) replay="$2"; shift 2 ;;
    --days) days="$2"; shift 2 ;;
    --start) start="$2"; shift 2 ;;
    --end) end="$2"; shift 2 ;;
    --new-ca) new_ca=1; shift ;;
    --revoke) revoke+=("$2"); shift 2 ;;
    -h|--help) usage; exit 0 ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *=*) pairs+=("$1"); shift ;;
    *) die "'$1' is not NAME=ROLE" ;;
  esac
done
command -v openssl > /dev/null || die "openssl not found (apt-get install openssl)"
range_ok() { [[ "$1" =~ ^([0-9]+)-([0-9]+)$ ]] && [ "${BASH_REMATCH[1]}" -le "${BASH_REMATCH[2]}" ] &&
             [ "${BASH_REMATCH[2]}" -le 232 ]; }
range_ok "$flight" || die "--flight-domains '$flight' is not LO-HI within 0-232"
range_ok "$replay" || die "--replay-domains '$replay' is not LO-HI within 0-232"
[[ "$days" =~ ^[1-9][0-9]*$ ]] || die "--days '$days' is not a positive whole number"
for t in "$start" "$end"; do
  [ -z "$t" ] || [[ "$t" =~ ^[0-9]{14}Z$ ]] || die "'$t' is not YYYYMMDDHHMMSSZ"
done

if [ ${#pairs[@]} -eq 0 ] && [ ${#revoke[@]} -eq 0 ]; then
  pairs=(io_bridge=io_bridge estimator=estimator planner_a=planner planner_b=planner
         tracker=tracker console=console launch=launch latency=latency recorder=recorder
         replayer=replayer)
fi
for h in $hosts; do pairs+=("clock_$h=clock"); done
for name in "${revoke[@]}"; do
  [ -f "$dir/identities/$name/cert.pem" ] || die "--revoke $name: no $dir/identities/$name/cert.pem"
done

# Topic lists per role: "PUBLISH|SUBSCRIBE", space separated, without the harrier/ prefix.
recorded="measurement truth command state mission trajectory planner_status customization customization_in_force"
role_topics() {
  case "$1" in
    io_bridge) echo "measurement truth|command" ;;
    estimator) echo "state|measurement command customization customization_in_force planner_status" ;;
    planner)   echo "trajectory planner_status customization_in_force|state mission customization customization_in_force" ;;
    tracker)   echo "command|state trajectory mission customization customization_in_force planner_status" ;;
    console)   echo "mission customization|planner_status customization customization_in_force mission" ;;
    launch)    echo "mission clock_ping|truth state command trajectory planner_status clock_pong" ;;
    latency)   echo "clock_ping|truth state command trajectory planner_status clock_pong" ;;
    clock)     echo "clock_pong|clock_ping" ;;
    recorder)  echo "|*" ;;
    replayer)  echo "$recorded|" ;;
    *) return 1 ;;
  esac
}
for p in "${pairs[@]}"; do
  name="${p%%=*}"; role="${p#*=}"
  [[ "$name" =~ ^[A-Za-z0-9_.-]+$ ]] || die "identity name '$name' must be [A-Za-z0-9_.-]+"
  role_topics "$role" > /dev/null || die "'$p': unknown role '$role' (see --help)"
done

mkdir -p "$dir/private" "$dir/identities"
chmod 700 "$dir/private"
dir="$(cd "$dir" && pwd)"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT

new_ca() {  # NAME SUBJECT_CN: a self-signed CA, DIR/NAME.pem and DIR/private/NAME.key
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/private/$1.key"
  chmod 600 "$dir/private/$1.key"
  openssl req -x509 -new -key "$dir/private/$1.key" -sha256 -days $((days * 3)) \
    -subj "/C=US/O=Harrier/CN=$2" -out "$dir/$1.pem" 2> /dev/null
}
if [ "$new_ca" = 1 ] || [ ! -f "$dir/ca.pem" ] || [ ! -f "$dir/private/ca.key" ]; then
  rm -rf "$dir/identities"/* "$dir/governance".* "$dir"/*.pem "$dir/private"/*
  new_ca ca "Harrier CA"
  echo "security_setup: new identity CA $dir/ca.pem"
fi
resign=0
if [ ! -f "$dir/permissions_ca.pem" ] || [ ! -f "$dir/private/permissions_ca.key" ]; then
  new_ca permissions_ca "Harrier permissions CA"
  echo "security_setup: new permissions authority $dir/permissions_ca.pem"
  resign=1  # every document signed before is no longer accepted
fi

# openssl ca's state: issued serials and an index, kept with the CA key.
[ -f "$dir/private/index.txt" ] || : > "$dir/private/index.txt"
[ -f "$dir/private/serial" ] || openssl rand -hex 16 > "$dir/private/serial"
[ -f "$dir/private/crlnumber" ] || echo 01 > "$dir/private/crlnumber"
cat > "$work/ca.cnf" <<EOF
[ ca ]
default_ca = harrier
[ harrier ]
dir = $dir/private
database = \$dir/index.txt
serial = \$dir/serial
crlnumber = \$dir/crlnumber
default_crl_days = $days
new_certs_dir = $work
certificate = $dir/ca.pem
private_key = $dir/private/ca.key
default_md = sha256
default_days = $days
policy = anything
unique_subject = no
copy_extensions = none
[ anything ]
countryName = optional
organizationName = optional
commonName = supplied
EOF

sign() {  # sign XML_IN P7S_OUT: S/MIME signed by the permissions authority, as Fast DDS reads it
  openssl smime -sign -text -in "$1" -out "$2" -signer "$dir/permissions_ca.pem" \
    -inkey "$dir/private/permissions_ca.key"
}

# Validity of grants, in the permissions document's format (UTC).
iso() { date -u -d "@$1" +%Y-%m-%dT%H:%M:%S; }
from_ts() {  # YYYYMMDDHHMMSSZ -> epoch seconds
  local t="$1"; date -u -d "${t:0:8} ${t:8:2}:${t:10:2}:${t:12:2}" +%s
}
now=$(date -u +%s)
grant_from=$(iso "$now"); grant_to=$(iso $((now + days * 86400)))
[ -z "$start" ] || grant_from=$(iso "$(from_ts "$start")")
[ -z "$end" ] || grant_to=$(iso "$(from_ts "$end")")

lo() { echo "${1%-*}"; }
hi() { echo "${1#*-}"; }

cat > "$dir/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$dir/governance.xml" "$dir/governance.p7s"
# A new permissions authority: the identities kept sign anew.
if [ "$resign" = 1 ]; then
  for xml in "$dir"/identities/*/permissions.xml; do
    [ -f "$xml" ] && sign "$xml" "${xml%.xml}.p7s"
  done
fi

topics_xml() {  # "a b" -> <topic>harrier/a</topic><topic>harrier/b</topic>
  local t out="" topics
  read -r -a topics <<< "$1"  # word split, no file name expansion of "*"
  for t in "${topics[@]}"; do out+="<topic>harrier/$t</topic>"; done
  echo "$out"
}
rule_xml() {  # range publish subscribe
  local pub="$2" sub="$3" out
  out="      <allow_rule>
        <domains><id_range><min>$(lo "$1")</min><max>$(hi "$1")</max></id_range></domains>"
  [ -z "$pub" ] || out+="
        <publish><topics>$(topics_xml "$pub")</topics></publish>"
  [ -z "$sub" ] || out+="
        <subscribe><topics>$(topics_xml "$sub")</topics></subscribe>"
  echo "$out
      </allow_rule>"
}

for p in "${pairs[@]}"; do
  name="${p%%=*}"; role="${p#*=}"
  id="$dir/identities/$name"
  rm -rf "$id"; mkdir -p "$id"
  openssl ecparam -name prime256v1 -genkey -noout -out "$work/key.pem"
  openssl pkcs8 -topk8 -nocrypt -in "$work/key.pem" -out "$id/key.pem"
  chmod 600 "$id/key.pem"
  openssl req -new -key "$id/key.pem" -subj "/C=US/O=Harrier/CN=$name" -out "$work/req.pem"
  dates=()
  [ -z "$start" ] || dates+=(-startdate "$start")
  [ -z "$end" ] || dates+=(-enddate "$end")
  openssl ca -batch -notext -config "$work/ca.cnf" "${dates[@]}" -in "$work/req.pem" \
    -out "$id/cert.pem" 2> "$work/ca.log" || { cat "$work/ca.log" >&2; die "cannot sign $name"; }

  topics="$(role_topics "$role")"
  pub="${topics%%|*}"; sub="${topics#*|}"
  rules=""
  case "$role" in
    replayer) rules="$(rule_xml "$replay" "$pub" "$sub")" ;;
    recorder) rules="$(rule_xml "$flight" "" "$sub")
$(rule_xml "$replay" "" "$sub")" ;;
    *) rules="$(rule_xml "$flight" "$pub" "$sub")" ;;
  esac
  # The subject exactly as Fast DDS prints the certificate's: RFC 2253 order, no spaces.
  cat > "$id/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name,O=Harrier,C=US</subject_name>
      <validity><not_before>$grant_from</not_before><not_after>$grant_to</not_after></validity>
$rules
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  sign "$id/permissions.xml" "$id/permissions.p7s"
  echo "security_setup: identity $name ($role) in $id"
done

for name in "${revoke[@]}"; do
  openssl ca -batch -config "$work/ca.cnf" -revoke "$dir/identities/$name/cert.pem" 2> "$work/ca.log" ||
    { cat "$work/ca.log" >&2; die "cannot revoke $name"; }
  echo "security_setup: revoked $name: copy $dir/crl.pem to every host"
done
# The revocation list every participant checks its peers (and itself) against.
openssl ca -batch -config "$work/ca.cnf" -gencrl -out "$dir/crl.pem" 2> "$work/ca.log" ||
  { cat "$work/ca.log" >&2; die "cannot write $dir/crl.pem"; }
