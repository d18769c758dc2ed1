#!/usr/bin/env bash
# CI dependencies of the export tests (tests/export.rs):
# - `cc` compiles and runs the C99 export; without it that test skips, so CI fails here
#   instead, loudly, naming what to install;
# - `octave-cli` runs the MATLAB export; installed through apt when missing, quietly and
#   pinned to the version this image's apt offers (Debian bookworm: octave 7.3.0-2).
#
# SYSID_CI_OCTAVE=0 skips the Octave install (the MATLAB test then says it skipped).
# OCTAVE_VERSION overrides the pin.
set -euo pipefail

OCTAVE_VERSION="${OCTAVE_VERSION:-7.3.0-2}"

if ! command -v cc >/dev/null 2>&1; then
    echo "ci-deps: no \`cc\` on PATH: the C export test needs a C99 compiler." >&2
    echo "ci-deps: install one, e.g. \`apt-get install --no-install-recommends gcc libc6-dev\`." >&2
    exit 1
fi

if [ "${SYSID_CI_OCTAVE:-1}" = "0" ]; then
    echo "ci-deps: SYSID_CI_OCTAVE=0: not installing octave-cli"
    exit 0
fi

if command -v octave-cli >/dev/null 2>&1; then
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "ci-deps: no octave-cli and no apt-get to install it (package \`octave\` $OCTAVE_VERSION)" >&2
    exit 1
fi

as_root=()
if [ "$(id -u)" != 0 ]; then
    as_root=(sudo)
fi

export DEBIAN_FRONTEND=noninteractive
"${as_root[@]}" apt-get -qq update
"${as_root[@]}" apt-get -qq install -y --no-install-recommends \
    "octave=$OCTAVE_VERSION" "octave-common=$OCTAVE_VERSION" >/dev/null

if ! command -v octave-cli >/dev/null 2>&1; then
    echo "ci-deps: apt installed octave $OCTAVE_VERSION but octave-cli is not on PATH" >&2
    exit 1
fi
echo "ci-deps: installed octave-cli ($(octave-cli --version | head -1))"
