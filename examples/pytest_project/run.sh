#!/usr/bin/env bash
# The outside project's tests, run as that project would run them: pytest in its own folder, the plugin
# loaded through the installed package's entry point.
set -euo pipefail
cd "$(dirname "$0")"
python -m pytest -q -p no:cacheprovider --hypothesis-profile=modboat-ci
