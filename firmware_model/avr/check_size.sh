#!/bin/sh
# Print what the AVR build uses and fail when it does not fit an ATmega328P:
# RAM = data + bss + noinit + the deepest stack measured over the stack workload
# (build/avr/stack.json, from djsm-simavr --replay), at most 2048 bytes, and the
# stack within the reserve HELLO reports; EEPROM = the slots and KB copies of the
# layout plus any .eeprom section, at most 1024 bytes; flash at most 32 KB.
set -eu
elf=$1
stats=$2
here=$(dirname "$0")
layout="$here/djsm_layout.h"
config="$here/avr_config.h"

avr-size "$elf"
section() { avr-size -A "$elf" | awk -v s="$1" '$1 == s { print $2; found = 1 } END { if (!found) print 0 }'; }
define() { awk -v n="$1" '$1 == "#define" && $2 == n { print $3 }' "$layout"; }
json() { sed -n "s/.*\"$1\": \([0-9]*\).*/\1/p" "$stats"; }

text=$(section .text); data=$(section .data); bss=$(section .bss); noinit=$(section .noinit)
eeprom_section=$(section .eeprom)
stack=$(json stack_high_water)
reserve=$(define MM_STACK_RESERVE)
ram_total=$(define MM_RAM_TOTAL)
ee_total=$(define MM_EEPROM_TOTAL)
ee_layout=$(( $(define MM_KB_B_OFFSET) + $(define MM_KB_SLOT_SIZE) ))
static=$((data + bss + noinit))
ram=$((static + stack))
ee=$((ee_layout + eeprom_section))
flash=$((text + data))
grep -q "AVR_STACK_RESERVE *MM_STACK_RESERVE" "$config" || { echo "avr_config.h: the stack reserve is not MM_STACK_RESERVE" >&2; exit 1; }

echo "flash:  $flash / 32768 bytes (text $text + data $data)"
echo "RAM:    $ram / $ram_total bytes (data $data + bss $bss + noinit $noinit + stack high-water $stack, measured)"
echo "        HELLO reports $((static + reserve)) (static $static + stack reserve $reserve)"
echo "EEPROM: $ee / $ee_total bytes (config slots and KB copies $ee_layout + .eeprom $eeprom_section)"
fail=0
[ "$ram" -le "$ram_total" ] || { echo "error: RAM $ram exceeds $ram_total bytes" >&2; fail=1; }
[ "$stack" -le "$reserve" ] || { echo "error: stack high-water $stack exceeds the reserve of $reserve" >&2; fail=1; }
[ "$((static + reserve))" -le "$ram_total" ] || { echo "error: static RAM + reserve exceeds $ram_total" >&2; fail=1; }
[ "$ee" -le "$ee_total" ] || { echo "error: EEPROM $ee exceeds $ee_total bytes" >&2; fail=1; }
[ "$flash" -le 32768 ] || { echo "error: flash $flash exceeds 32768 bytes" >&2; fail=1; }
exit $fail
