#!/usr/bin/env bash
# Debian's Chromium for the browser tests (tests/browser) and poppler's pdftoppm for the
# report's rendering test: installed when missing. Playwright drives Chromium by path; no
# browser is ever downloaded (`playwright install` is not used).
set -euo pipefail

CHROMIUM="${SHOCKLAB_CHROMIUM:-/usr/bin/chromium}"

need=()
if ! { [ -x "$CHROMIUM" ] && "$CHROMIUM" --version >/dev/null 2>&1; }; then
    need+=(chromium)
fi
if ! command -v pdftoppm >/dev/null 2>&1; then
    need+=(poppler-utils)
fi
if [ "${#need[@]}" -eq 0 ]; then
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "ensure-chromium: missing ${need[*]}; as root: apt-get install -y ${need[*]}" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
# A fresh machine may have no package lists yet: update once when the install cannot start.
if ! apt-get install -y "${need[@]}"; then
    apt-get update
    apt-get install -y "${need[@]}"
fi
"$CHROMIUM" --version
