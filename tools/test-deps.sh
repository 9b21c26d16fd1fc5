#!/usr/bin/env bash
# What the tests need beyond Python packages: headless Chromium (Debian package chromium)
# for the browser tests of the HTML report and of the viewer (Playwright, from the test
# extra, drives this Chromium by its path and downloads no browser of its own). Installs it
# with apt-get if it is missing.
set -euo pipefail
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
  exit 0
fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends chromium >/dev/null
