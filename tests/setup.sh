#!/usr/bin/env bash
# Installs the independent readers the tests use: the Python mcap libraries (an MCAP
# decoder that shares no code with cemdem) and the Rerun CLI of the same version as the crate.
set -euo pipefail
python3 -m pip install --quiet --disable-pip-version-check "mcap==1.*" "mcap-protobuf-support==0.5.*" "rerun-sdk==0.36.3" --root-user-action=ignore
