#!/usr/bin/env bash
# Rebuild assets/web/three.bundle.min.js from the npm package `three` (MIT), pinned in
# tools/web/package.json: the modules named in tools/web/three-entry.js, tree-shaken and
# minified by esbuild into one script that sets the global `THREE`. The viewer page
# (`sweep --html`) inlines it, so it works offline from file://. Needs node and npm.
set -euo pipefail
cd "$(dirname "$0")"
npm ci --no-audit --no-fund --silent
v=$(node -p 'JSON.parse(require("fs").readFileSync("node_modules/three/package.json")).version')
npx esbuild three-entry.js --bundle --minify --format=iife --global-name=THREE \
  --legal-comments=none \
  --banner:js="/* three.js r$v (npm three@$v), MIT licence: Copyright 2010-2026 three.js authors; see assets/web/THREE_LICENSE. Bundled parts: tools/web/three-entry.js */" --outfile=../../assets/web/three.bundle.min.js
cp node_modules/three/LICENSE ../../assets/web/THREE_LICENSE
echo "three $v -> assets/web/three.bundle.min.js ($(wc -c < ../../assets/web/three.bundle.min.js) bytes)"
