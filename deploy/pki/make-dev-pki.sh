#!/usr/bin/env bash
# Makes a development PKI for the rover link (docs/security.md): a CA and, signed by it, the rover
# server's certificate and two client identities, a commander and an observer. The client's role
# is its certificate's OU. Keys are EC P-256; certificates last 825 days, the CA ten years.
#
#   deploy/pki/make-dev-pki.sh [DIR]     # default DIR: var/pki/ beside deploy/
#
# Writes ca.crt, ca.key, server.{crt,key}, commander.{crt,key}, observer.{crt,key} into DIR. An
# existing DIR is left alone (delete it to start again). The PKI is made in a temporary folder and
# renamed into place, so two programs that start together end up with the same CA.
# Environment: ROVER_PKI_DAYS (leaf validity, default 825), ROVER_PKI_HOSTS (extra server names,
# space-separated, added to localhost, 127.0.0.1, ::1 and this machine's hostname).
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
dir=${1:-$root/var/pki}
days=${ROVER_PKI_DAYS:-825}
command -v openssl >/dev/null || { echo "make-dev-pki: openssl is not installed (deploy/install-deps.sh)" >&2; exit 1; }
if [ -f "$dir/ca.crt" ]; then
  echo "make-dev-pki: $dir already holds a PKI; left alone"
  exit 0
fi
mkdir -p "$(dirname "$dir")"
tmp=$(mktemp -d "$(dirname "$dir")/.pki.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
umask 077

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

key "$tmp/ca.key"
openssl req -x509 -new -key "$tmp/ca.key" -sha256 -days 3650 -subj "/O=LSR rover (development)/CN=LSR development CA" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
  -out "$tmp/ca.crt" 2>/dev/null

sans="DNS:localhost,IP:127.0.0.1,IP:::1"
host=$(hostname 2>/dev/null || true)
[ -n "$host" ] && sans="$sans,DNS:$host"
for h in ${ROVER_PKI_HOSTS:-}; do
  if [[ $h =~ ^[0-9.:]+$ ]]; then sans="$sans,IP:$h"; else sans="$sans,DNS:$h"; fi
done

# leaf NAME OU USAGE [SAN]
leaf() {
  local name=$1 ou=$2 usage=$3 san=${4:-}
  key "$tmp/$name.key"
  openssl req -new -key "$tmp/$name.key" -subj "/O=LSR rover (development)/OU=$ou/CN=$name" -out "$tmp/$name.csr" 2>/dev/null
  {
    echo "basicConstraints=critical,CA:FALSE"
    echo "keyUsage=critical,digitalSignature"
    echo "extendedKeyUsage=$usage"
    [ -n "$san" ] && echo "subjectAltName=$san"
  } >"$tmp/$name.ext"
  openssl x509 -req -in "$tmp/$name.csr" -CA "$tmp/ca.crt" -CAkey "$tmp/ca.key" -CAcreateserial -sha256 \
    -days "$days" -extfile "$tmp/$name.ext" -out "$tmp/$name.crt" 2>/dev/null
  rm -f "$tmp/$name.csr" "$tmp/$name.ext"
}
leaf server server serverAuth "$sans"
leaf commander commander clientAuth
leaf observer observer clientAuth
rm -f "$tmp"/*.srl
chmod 644 "$tmp"/*.crt
chmod 755 "$tmp"

if mv -T "$tmp" "$dir" 2>/dev/null; then
  trap - EXIT
  echo "make-dev-pki: made a CA, server, commander and observer certificates in $dir"
elif [ -f "$dir/ca.crt" ]; then
  echo "make-dev-pki: $dir was made meanwhile by another program; left alone"
else
  echo "make-dev-pki: cannot move the PKI into $dir" >&2
  exit 1
fi
