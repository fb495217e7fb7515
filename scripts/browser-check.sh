#!/usr/bin/env bash
# The replay pages in a real browser. Installs headless Chromium from
# Debian's packages and playwright-core from npm (into target/, never a
# browser download of its own) if they are missing, runs the demo once
# (`host-trainer demo --runs 1`) unless given a demo's output directory,
# and opens every replay.html in it with scripts/browser-check.cjs: console
# errors, blank canvases, a ball that does not move, or anything drawn
# outside its canvas fail the check. Screenshots are kept for a person to
# look at.
#
# Usage: scripts/browser-check.sh [DEMO_DIR [SCREENSHOT_DIR]]
#   default DEMO_DIR: target/browser-check/demo (written by this script)
#   default SCREENSHOT_DIR: target/browser-check/screenshots
set -euo pipefail
cd "$(dirname "$0")/.."

WORK=target/browser-check
DEMO=${1:-}
SHOTS=${2:-$WORK/screenshots}
# The version the check was written against; pinned so that a new release
# cannot change the check unseen.
PLAYWRIGHT=playwright-core@1.65.2
CHROMIUM=/usr/bin/chromium

fail() { echo "browser check: $*" >&2; exit 1; }

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"
  elif command -v sudo >/dev/null 2>&1; then sudo "$@"
  else fail "need root (or sudo) to run: $*"
  fi
}

apt_install() {
  # The package lists may be missing or old on a fresh machine.
  as_root apt-get update -qq || fail "apt-get update failed; cannot install $*"
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null \
    || fail "cannot install $* from Debian's packages"
}

if [ ! -x "$CHROMIUM" ]; then
  echo "installing chromium (Debian package)"
  apt_install chromium
  [ -x "$CHROMIUM" ] || fail "the chromium package did not install $CHROMIUM"
fi
"$CHROMIUM" --version 2>/dev/null || fail "$CHROMIUM does not run"

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "installing nodejs and npm (Debian packages)"
  apt_install nodejs npm
fi

MODULES=$WORK/node
if [ ! -f "$MODULES/node_modules/playwright-core/package.json" ] \
  || ! grep -q "\"version\": \"${PLAYWRIGHT#*@}\"" "$MODULES/node_modules/playwright-core/package.json"; then
  echo "installing $PLAYWRIGHT (npm) into $MODULES"
  mkdir -p "$MODULES"
  # playwright-core has no dependencies and downloads no browser on install.
  (cd "$MODULES" && npm install --no-save --no-package-lock --no-audit --no-fund --loglevel=error "$PLAYWRIGHT") \
    || fail "cannot install $PLAYWRIGHT from npm"
fi

if [ -z "$DEMO" ]; then
  DEMO=$WORK/demo
  echo "running host-trainer demo --runs 1 into $DEMO"
  cargo build --quiet -p host-trainer
  rm -rf "$DEMO"
  ./target/debug/host-trainer demo --runs 1 -o "$DEMO" >/dev/null
fi
mapfile -t PAGES < <(find "$DEMO" -name replay.html | sort)
[ "${#PAGES[@]}" -gt 0 ] || fail "no replay.html under $DEMO"

NODE_PATH="$PWD/$MODULES/node_modules" node scripts/browser-check.cjs \
  --chromium "$CHROMIUM" --out "$SHOTS" "${PAGES[@]}"
