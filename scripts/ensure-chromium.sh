#!/usr/bin/env bash
# Debian's Chromium for the browser tests (tests/browser): installed when it is missing.
# Playwright drives it by path; no browser is ever downloaded (`playwright install` is not used).
set -euo pipefail

CHROMIUM="${SHOCKLAB_CHROMIUM:-/usr/bin/chromium}"

if [ -x "$CHROMIUM" ] && "$CHROMIUM" --version >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "ensure-chromium: $CHROMIUM is missing; as root: apt-get install -y chromium" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
# A fresh machine may have no package lists yet: update once when the install cannot start.
if ! apt-get install -y chromium; then
    apt-get update
    apt-get install -y chromium
fi
"$CHROMIUM" --version
