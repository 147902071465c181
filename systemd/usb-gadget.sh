#!/usr/bin/env bash
# The USB gadget the navigator sees: one CDC ACM serial function (the appliance's /dev/ttyGS0)
# through configfs (libcomposite). Idempotent: `setup` on a set-up gadget and `teardown` on an
# absent one change nothing and succeed.
#
# usage: usb-gadget.sh setup|teardown|status [--dry-run] [--configfs DIR] [--udc NAME]
#   --dry-run      print every configfs write, mkdir, link and rmdir instead of doing it
#   --configfs DIR configfs mount point (default /sys/kernel/config; a plain directory works
#                  for tests, where the kernel's attribute files are simply created)
#   --udc NAME     the USB device controller to bind (default: the first in /sys/class/udc)
#
# ACM `protocol` is written 0 (no AT commands) where the kernel has the attribute (Linux 6.x),
# so that a host's ModemManager does not take the port for a modem; 90-navgate-gadget.rules
# says the same to ModemManager on both sides with ID_MM_DEVICE_IGNORE.
set -euo pipefail

GADGET=navgate
VENDOR=0x1d6b  # Linux Foundation
PRODUCT=0x0104 # Multifunction Composite Gadget
MANUFACTURER=navgate
PRODUCT_NAME="navgate corrected GPS"

action=${1:-}
[ $# -gt 0 ] && shift
dry_run=0
configfs=/sys/kernel/config
udc=""
while [ $# -gt 0 ]; do
  case $1 in
    --dry-run) dry_run=1 ;;
    --configfs) configfs=${2:?--configfs needs a directory}; shift ;;
    --udc) udc=${2:?--udc needs a controller name}; shift ;;
    *) echo "usb-gadget.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

g=$configfs/usb_gadget/$GADGET

# write FILE VALUE: only when the value differs (idempotent; configfs refuses some rewrites).
write() {
  local file=$1 value=$2
  if [ $dry_run = 1 ]; then
    echo "write $file $value"
    return
  fi
  if [ -f "$file" ] && [ "$(cat "$file")" = "$value" ]; then
    return
  fi
  printf '%s\n' "$value" >"$file"
}

make_dir() {
  if [ $dry_run = 1 ]; then
    echo "mkdir $1"
  elif [ ! -d "$1" ]; then
    mkdir -p "$1"
  fi
}

remove_dir() {
  if [ $dry_run = 1 ]; then
    echo "rmdir $1"
  elif [ -d "$1" ]; then
    rmdir "$1"
  fi
}

first_udc() {
  if [ -n "$udc" ]; then
    echo "$udc"
  elif [ -d /sys/class/udc ]; then
    find /sys/class/udc -mindepth 1 -maxdepth 1 -printf '%f\n' | sort | head -n 1
  fi
}

setup() {
  if [ $dry_run = 0 ] && [ "$configfs" = /sys/kernel/config ]; then
    modprobe libcomposite 2>/dev/null || true
    [ -d "$configfs/usb_gadget" ] || {
      echo "usb-gadget.sh: $configfs/usb_gadget missing (configfs not mounted or no libcomposite)" >&2
      exit 1
    }
  fi
  make_dir "$g"
  write "$g/idVendor" $VENDOR
  write "$g/idProduct" $PRODUCT
  write "$g/bcdDevice" 0x0100
  write "$g/bcdUSB" 0x0200
  make_dir "$g/strings/0x409"
  local serial
  serial=$(head -c 16 /etc/machine-id 2>/dev/null || true)
  write "$g/strings/0x409/serialnumber" "${serial:-navgate0}"
  write "$g/strings/0x409/manufacturer" "$MANUFACTURER"
  write "$g/strings/0x409/product" "$PRODUCT_NAME"
  make_dir "$g/configs/c.1/strings/0x409"
  write "$g/configs/c.1/strings/0x409/configuration" "CDC ACM"
  write "$g/configs/c.1/MaxPower" 100
  make_dir "$g/functions/acm.usb0"
  if [ $dry_run = 1 ] || [ -e "$g/functions/acm.usb0/protocol" ]; then
    write "$g/functions/acm.usb0/protocol" 0
  fi
  if [ $dry_run = 1 ]; then
    echo "link $g/configs/c.1/acm.usb0 -> $g/functions/acm.usb0"
  elif [ ! -e "$g/configs/c.1/acm.usb0" ]; then
    ln -s "$g/functions/acm.usb0" "$g/configs/c.1/acm.usb0"
  fi
  local controller
  controller=$(first_udc)
  if [ -z "$controller" ]; then
    echo "usb-gadget.sh: no USB device controller (/sys/class/udc is empty); gadget left unbound" >&2
    [ $dry_run = 1 ] && return 0
    exit 1
  fi
  if [ $dry_run = 0 ] && [ -f "$g/UDC" ] && [ -n "$(cat "$g/UDC")" ]; then
    return
  fi
  write "$g/UDC" "$controller"
}

teardown() {
  if [ $dry_run = 0 ] && [ ! -d "$g" ]; then
    return
  fi
  if [ $dry_run = 1 ] || { [ -f "$g/UDC" ] && [ -n "$(cat "$g/UDC")" ]; }; then
    write "$g/UDC" ""
  fi
  if [ $dry_run = 1 ]; then
    echo "unlink $g/configs/c.1/acm.usb0"
  elif [ -L "$g/configs/c.1/acm.usb0" ]; then
    rm "$g/configs/c.1/acm.usb0"
  fi
  # A plain test directory holds the attribute files configfs would provide itself.
  if [ $dry_run = 0 ] && [ "$configfs" != /sys/kernel/config ]; then
    find "$g" -type f -delete
  fi
  remove_dir "$g/configs/c.1/strings/0x409"
  if [ $dry_run = 0 ] && [ "$configfs" != /sys/kernel/config ]; then
    remove_dir "$g/configs/c.1/strings"
  fi
  remove_dir "$g/configs/c.1"
  remove_dir "$g/functions/acm.usb0"
  remove_dir "$g/strings/0x409"
  if [ $dry_run = 0 ] && [ "$configfs" != /sys/kernel/config ]; then
    for d in configs functions strings; do
      remove_dir "$g/$d"
    done
  fi
  remove_dir "$g"
}

status() {
  if [ ! -d "$g" ]; then
    echo "absent"
  elif [ -f "$g/UDC" ] && [ -n "$(cat "$g/UDC")" ]; then
    echo "bound to $(cat "$g/UDC")"
  else
    echo "configured, unbound"
  fi
}

case $action in
  setup) setup ;;
  teardown) teardown ;;
  status) status ;;
  *) echo "usage: usb-gadget.sh setup|teardown|status [--dry-run] [--configfs DIR] [--udc NAME]" >&2; exit 2 ;;
esac
