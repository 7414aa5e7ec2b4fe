#!/usr/bin/env bash
# Installs Mesa's lavapipe (Vulkan on the CPU) from Debian bookworm-backports
# (Mesa 25): the stock bookworm Mesa (22.3.6) runs the node, but its
# timestamp queries do not time the passes and it has no ray queries.
#
# The backports suite is added by copying the machine's own bookworm apt
# entry with the suite changed (whatever mirror the machine already uses);
# only the Mesa packages are pinned to it, everything else keeps its suite.
# Run as root. Idempotent. On a machine that is not Debian bookworm it only
# installs the distribution's own packages.
set -euo pipefail

PKGS=(libvulkan1 mesa-vulkan-drivers)
EXTRA=("$@")

codename=""
if [ -r /etc/os-release ]; then
    # shellcheck disable=SC1091
    codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
fi

if [ "$codename" != "bookworm" ]; then
    apt-get update
    apt-get install -y "${PKGS[@]}" "${EXTRA[@]}"
    exit 0
fi

src=/etc/apt/sources.list.d/sao-bookworm-backports.sources
if ! grep -rqs 'bookworm-backports' /etc/apt/sources.list /etc/apt/sources.list.d/; then
    # deb822 stanza (Debian's default since bookworm) whose Suites name
    # bookworm itself: copy it with only the suite line changed.
    stanza=""
    for f in /etc/apt/sources.list.d/*.sources; do
        [ -f "$f" ] || continue
        stanza=$(awk -v RS= '/(^|\n)Suites:([^\n]* )?bookworm( |\n|$)/ && /(^|\n)Types:[^\n]*deb( |\n|$)/ { print; exit }' "$f")
        [ -n "$stanza" ] && break
    done
    if [ -n "$stanza" ]; then
        printf '%s\n' "$stanza" | sed -E 's/^Suites:.*/Suites: bookworm-backports/' > "$src"
    else
        # One-line format: the first `deb URI bookworm COMPONENTS` line.
        line=$(grep -hsE '^deb[[:space:]]+(\[[^]]*\][[:space:]]+)?[^[:space:]]+[[:space:]]+bookworm[[:space:]]' \
            /etc/apt/sources.list /etc/apt/sources.list.d/*.list | head -n 1 || true)
        if [ -z "$line" ]; then
            echo "install-lavapipe: no bookworm apt entry to copy; add bookworm-backports by hand" >&2
            exit 1
        fi
        printf '%s\n' "$line" | sed -E 's/([[:space:]])bookworm([[:space:]])/\1bookworm-backports\2/' \
            > /etc/apt/sources.list.d/sao-bookworm-backports.list
    fi
fi

# Only Mesa's packages and libdrm (whose newer version Mesa 25 needs) come
# from backports (the backport is built on bookworm's own LLVM 15).
cat > /etc/apt/preferences.d/sao-mesa-backports <<'PIN'
Package: mesa-* libdrm* libgl1-mesa-* libglx-mesa0 libegl-mesa0 libgbm1 libglapi-mesa libosmesa6 libxatracker2 libd3dadapter9-mesa
Pin: release n=bookworm-backports
Pin-Priority: 990
PIN

apt-get update
apt-get install -y "${PKGS[@]}" "${EXTRA[@]}"
dpkg-query -W -f='${Package} ${Version}\n' mesa-vulkan-drivers
