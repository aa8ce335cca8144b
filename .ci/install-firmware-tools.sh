#!/bin/sh
# Install the Debian/Ubuntu packages that validate/test_c_strict.py, test_cortex_m.py and
# test_c_sanitize.py need: host compilers (gcc, clang; ASan/UBSan come with them), the Arm
# bare-metal toolchain with newlib, QEMU for the Cortex-M run, and clang's sanitizer runtime.
# Idempotent and quiet: does nothing when every tool is already there; otherwise one
# `apt-get update`, then `apt-get install`. Runs as root, or through sudo when available.
set -eu

PACKAGES="gcc g++ clang libclang-rt-14-dev cmake gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"

have_all() {
    for tool in gcc g++ clang cmake arm-none-eabi-gcc arm-none-eabi-nm qemu-system-arm; do
        command -v "$tool" >/dev/null 2>&1 || return 1
    done
    # newlib: the hard-float Cortex-M4 multilib's libc and libm
    for lib in libc.a libm.a; do
        path=$(arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard \
               -print-file-name="$lib")
        [ -f "$path" ] || return 1
    done
    for pkg in $PACKAGES; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" || return 1
    done
    return 0
}

if have_all; then
    echo "firmware tools: already installed"
    exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
    SUDO=""
elif command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
else
    echo "install-firmware-tools: need root or sudo to install: $PACKAGES" >&2
    exit 1
fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $PACKAGES >/dev/null
have_all || { echo "install-firmware-tools: tools still missing after install" >&2; exit 1; }
echo "firmware tools: installed ($PACKAGES)"
