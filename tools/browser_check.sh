#!/usr/bin/env bash
# view.html and crane serve's live page in a real browser (tools/browser_check.py,
# tools/serve_check.py): installs Debian's chromium if missing
# (apt-get, as root), sets up a virtual environment with websocket-client, builds the release
# binary if needed, runs the checks. Screenshots in $CRANE_BROWSER_ARTEFACTS (default
# target/browser-artefacts). Exits non-zero when a check fails.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v chromium >/dev/null 2>&1; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium >/dev/null ||
    { apt-get update >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium >/dev/null; }
fi
venv=target/browser-venv
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import websocket' 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check 'websocket-client>=1.6,<2'
fi
cargo build --release --quiet -p crane-cli
art="${CRANE_BROWSER_ARTEFACTS:-target/browser-artefacts}"
status=0
"$venv/bin/python" tools/browser_check.py --crane target/release/crane --artefacts "$art" || status=1
"$venv/bin/python" tools/serve_check.py --crane target/release/crane --artefacts "$art" || status=1
exit $status
