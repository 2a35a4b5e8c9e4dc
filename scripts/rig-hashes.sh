#!/usr/bin/env bash
# Lockstep runs of the built-in rigs with one hilrig binary, and each recording's per-topic
# payload hashes (scripts/payload-hashes.py). Run it with the binary from before a structural
# change and with the one after; the two outputs must be identical.
#
# Usage: scripts/rig-hashes.sh HILRIG_BINARY OUT_DIR [RIG …]   (default: awd-car truck-6x6
# mining-dump-truck). Each run uses its own iceoryx2 prefix.
set -euo pipefail
bin=$1 out=$2
shift 2
rigs=("$@")
[ ${#rigs[@]} -gt 0 ] || rigs=(awd-car truck-6x6 mining-dump-truck)
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
for rig in "${rigs[@]}"; do
    HILRIG_IPC_PREFIX="hash_$$_${rig//-/_}_" "$bin" run "builtin:$rig" --mode lockstep \
        --out "$out/$rig" > "$out/$rig.log" 2>&1 || echo "$rig: exit $?"
    echo "== $rig"
    python3 "$here/payload-hashes.py" "$out/$rig/run.mcap"
done
