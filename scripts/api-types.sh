#!/usr/bin/env bash
# The dashboard's API types, generated from the running schema: dump create_app().openapi()
# and run openapi-typescript on it. Usage: scripts/api-types.sh [OUT] (default: the committed file).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-frontend/src/api/schema.d.ts}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
.venv/bin/python scripts/dump_openapi.py "$tmp/openapi.json"
frontend/node_modules/.bin/openapi-typescript "$tmp/openapi.json" --default-non-nullable false --output "$out" >/dev/null
