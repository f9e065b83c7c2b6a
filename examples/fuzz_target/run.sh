#!/usr/bin/env bash
# A custom fuzz target: the campaign must find the planted slip (exit 1), and its replay must reproduce it.
set -euo pipefail
cd "$(dirname "$0")"
out="${EXAMPLES_OUT:-$(mktemp -d)}/fuzz_target"
rm -rf "$out"
set +e
modboat-verify fuzz --plugin amplitude_limiter --target limiter --seconds 2 --seed 1 --out "$out" --quiet | tee "$out.log"
rc=${PIPESTATUS[0]}
set -e
if [ "$rc" -ne 1 ]; then echo "fuzz_target: expected the campaign to find the planted slip (exit 1), got $rc" >&2; exit 1; fi
# the replay command exactly as the campaign printed it
replay=$(sed -n 's/^  replay: //p' "$out.log" | head -n 1)
case "$replay" in *"--plugin amplitude_limiter"*) ;; *) echo "fuzz_target: replay line lacks --plugin: $replay" >&2; exit 1;; esac
set +e
$replay
rc=$?
set -e
if [ "$rc" -ne 1 ]; then echo "fuzz_target: the printed replay command did not reproduce (exit $rc)" >&2; exit 1; fi
echo "fuzz_target: found, shrunk and replayed"
