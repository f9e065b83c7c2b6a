#!/usr/bin/env bash
# Run every example; exit 1 if any fails (each prints why). EXAMPLES_OUT=DIR keeps their outputs.
set -uo pipefail
cd "$(dirname "$0")"
export EXAMPLES_OUT="${EXAMPLES_OUT:-$(mktemp -d)}"
mkdir -p "$EXAMPLES_OUT"
failed=()
run() {
  local name=$1; shift
  echo "==== example: $name"
  local t0=$SECONDS
  if "$@"; then
    echo "==== example: $name passed ($((SECONDS - t0)) s)"
  else
    echo "==== example: $name FAILED ($((SECONDS - t0)) s)" >&2
    failed+=("$name")
  fi
}
run fuzz_target ./fuzz_target/run.sh
run pytest_project ./pytest_project/run.sh
run guard_session python guard_session/session.py "$EXAMPLES_OUT/guard_session"
run first_design ./first_design/run.sh
if [ "${#failed[@]}" -gt 0 ]; then
  echo "examples failed: ${failed[*]}" >&2
  exit 1
fi
echo "examples: all passed"
