#!/usr/bin/env bash
# Installs what the tests use as independent checks: the Python mcap libraries (an MCAP
# decoder that shares no code with cemdem), the Rerun CLI of the crate's version (a real
# receiver and `rerun rrd verify`), and Debian's Chromium with a DevTools client (the web
# viewer in a real browser, and Pillow to measure its screenshots).
set -euo pipefail
python3 -m pip install --quiet --disable-pip-version-check --root-user-action=ignore \
  "mcap==1.*" "mcap-protobuf-support==0.5.*" "rerun-sdk==0.36.3" "websocket-client==1.*" "pillow>=9"
if ! command -v chromium >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
