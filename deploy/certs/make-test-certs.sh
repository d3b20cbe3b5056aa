#!/usr/bin/env bash
# Make a throw-away certificate authority and certificates for testing btfleet's TLS router
# configuration. NOT for production: keys are unencrypted and valid for 30 days.
#
#   deploy/certs/make-test-certs.sh DIR [CN ...]
#
# writes DIR/ca.pem (+ ca-key.pem, unless DIR already has both: then they sign the rest), DIR/router.pem (+ router-key.pem, CN $ROUTER_CN or router-a,
# valid for localhost, 127.0.0.1 and $ROUTER_HOST if set) and DIR/<CN>.pem (+ <CN>-key.pem) for
# every other CN given, e.g. r1 operator visitor: one per fleet member, CN = its id (the world's is
# "world"); `btfleet deploy members FLEET.toml` prints them. Private keys are mode 600; never commit them.
set -euo pipefail
dir=${1:?usage: make-test-certs.sh DIR [CN ...]}
shift
mkdir -p "$dir"
cd "$dir"
umask 077
days=30

# Reuse the CA already in DIR, so certificates made in several runs trust each other.
if [[ ! -f ca.pem || ! -f ca-key.pem ]]; then
  openssl req -x509 -newkey rsa:2048 -nodes -days "$days" -subj "/CN=btfleet-test-ca" \
    -keyout ca-key.pem -out ca.pem 2>/dev/null
fi

issue() { # issue FILE-STEM CN
  local stem=$1 cn=$2 san="DNS:localhost,IP:127.0.0.1"
  if [[ $stem == router && -n ${ROUTER_HOST:-} ]]; then
    if [[ $ROUTER_HOST =~ ^[0-9.]+$ ]]; then san="$san,IP:$ROUTER_HOST"; else san="$san,DNS:$ROUTER_HOST"; fi
  fi
  printf 'subjectAltName=%s\nbasicConstraints=CA:FALSE\nkeyUsage=digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth,clientAuth\n' \
    "$san" > "$stem.ext"
  openssl req -newkey rsa:2048 -nodes -subj "/CN=$cn" -keyout "$stem-key.pem" -out "$stem.csr" 2>/dev/null
  openssl x509 -req -in "$stem.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days "$days" \
    -extfile "$stem.ext" -out "$stem.pem" 2>/dev/null
  rm -f "$stem.csr" "$stem.ext"
}

issue router "${ROUTER_CN:-router-a}"
for cn in "$@"; do issue "$cn" "$cn"; done
rm -f ca.srl
chmod 644 ./*.pem
chmod 600 ./*-key.pem
echo "certificates in $(pwd): $(ls ./*.pem | tr '\n' ' ')"
