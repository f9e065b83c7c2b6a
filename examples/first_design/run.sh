#!/usr/bin/env bash
# A first tail design: certify it, read the hint that repairs it, apply it, certify again.
set -euo pipefail
cd "$(dirname "$0")"
out="${EXAMPLES_OUT:-$(mktemp -d)}/first_design"
mkdir -p "$out"

echo "== 1. certify the first design (the square raft, to keep it short)"
set +e
modboat-verify certify first-tail.toml --config square --quiet --hints --json > "$out/first.json"
rc=$?
set -e
if [ "$rc" -ne 1 ]; then echo "first_design: expected UNSAFE (exit 1), got $rc" >&2; exit 1; fi

echo "== 2. the hints, and the one to apply"
python - "$out/first.json" "$out/repaired.toml" <<'PY'
import json, sys
cert = json.load(open(sys.argv[1]))
failed = [o["id"] for o in cert["obligations"] if o["safety"] and not o["holds"]]
print("fails:", " ".join(failed))
for h in cert["hints"]:
    print("  hint:", h["message"])
# the hint that makes H hold and leaves no other claim failing at its value
fix = [h for h in cert["hints"] if h["obligation"] == "H" and "holds_at" in h
       and all(v == "holds" for v in h.get("others_at_value", {}).values())]
if not fix:
    sys.exit("first_design: no single-parameter hint repairs every failing claim")
h = fix[0]
print(f"apply: {h['parameter']} = {h['holds_at']!r} {h['unit']} (checked: it holds there)")
text = open("first-tail.toml").read()
key = {"theta_w": "theta_w", "r_p": "r_p", "A_max": "amplitude_max_rad"}[h["parameter"]]
lines = [f"{key} = {h['holds_at']!r}    # from the hint" if ln.split("=")[0].strip() == key else ln
         for ln in text.splitlines()]
open(sys.argv[2], "w").write("\n".join(lines).replace('name = "first-tail"', 'name = "first-tail-repaired"') + "\n")
PY

echo "== 3. certify the repaired design"
modboat-verify certify "$out/repaired.toml" --config square --quiet --no-hints | sed -n '1,16p'
echo "first_design: repaired with the hint, certified SAFE"
