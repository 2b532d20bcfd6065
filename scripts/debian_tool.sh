# Sourced by the scripts that need a Debian program (Chromium, bubblewrap): installs it with
# apt-get where it is missing and the script runs as root, as on CI and in containers.
#
#   ensure_debian_tool COMMAND PACKAGE "WHY" || ...   # returns 1 if it is still missing

ensure_debian_tool() {
    local command="$1" package="$2" why="$3"
    if command -v "$command" >/dev/null 2>&1; then
        return 0
    fi
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "[setup] installing Debian's $package $why"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$package" >/dev/null
        return 0
    fi
    echo "[setup] $package is missing and cannot be installed here (needs root and apt-get);" \
        "it is needed $why" >&2
    return 1
}
