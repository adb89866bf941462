#!/bin/sh
# RAM one pyxy_state needs, per frame width, as the cross compiler lays it out.
# Usage: ram_table.sh CROSS_CC CROSS_SIZE "CROSS_CFLAGS" BUILD_DIR   (make cross runs it)
# For each configuration a probe file defines one pyxy_state; its .bss size is sizeof(pyxy_state).
set -eu
cc=$1
size=$2
cflags=$3
out=$4
mkdir -p "$out"
probe="$out/ram_probe.c"
printf '#include "pyxy.h"\npyxy_state pyxy_ram_probe;\n' > "$probe"
echo
echo "RAM per frame: sizeof(pyxy_state) in bytes ($cc -mcpu=cortex-m0)"
echo
echo "| PYXY_MAX_WIDTH | runs per row (PYXY_MAX_RUNS) | with moments | without moments (PYXY_MOMENTS=0) |"
echo "| ---: | --- | ---: | ---: |"
for width in 80 160 320 640; do
    for runs in "$width" $((width / 2)); do
        if [ "$runs" = "$width" ]; then what="$runs (any min_run)"; else what="$runs (min_run >= 2)"; fi
        line="| $width | $what |"
        for moments in 1 0; do
            # shellcheck disable=SC2086  # cflags is a list of flags
            $cc $cflags -DPYXY_MAX_WIDTH="$width" -DPYXY_MAX_RUNS="$runs" -DPYXY_MOMENTS="$moments" \
                -c "$probe" -o "$out/ram_probe.o"
            bytes=$($size "$out/ram_probe.o" | awk 'NR == 2 { print $3 }')
            line="$line $bytes |"
        done
        echo "$line"
    done
done
# A lean configuration: PYXY_MAX_OPEN below the worst case (a frame that needs more gives PYXY_E_BLOBS).
line="| 320 | 160, PYXY_MAX_OPEN=64 |"
for moments in 1 0; do
    # shellcheck disable=SC2086
    $cc $cflags -DPYXY_MAX_WIDTH=320 -DPYXY_MAX_RUNS=160 -DPYXY_MAX_OPEN=64 -DPYXY_MOMENTS="$moments" \
        -c "$probe" -o "$out/ram_probe.o"
    line="$line $($size "$out/ram_probe.o" | awk 'NR == 2 { print $3 }') |"
done
echo "$line"
# The caller's blob array: sizeof(pyxy_blob) per finished blob kept.
printf '#include "pyxy.h"\npyxy_blob pyxy_ram_probe;\n' > "$probe"
line="| blob array | bytes per blob |"
for moments in 1 0; do
    # shellcheck disable=SC2086
    $cc $cflags -DPYXY_MOMENTS="$moments" -c "$probe" -o "$out/ram_probe.o"
    line="$line $($size "$out/ram_probe.o" | awk 'NR == 2 { print $3 }') |"
done
echo "$line"
# The classification tables (one box per signature): the same with or without moments.
printf '#include "pyxy.h"\npyxy_tables pyxy_ram_probe;\n' > "$probe"
# shellcheck disable=SC2086
$cc $cflags -c "$probe" -o "$out/ram_probe.o"
bytes=$($size "$out/ram_probe.o" | awk 'NR == 2 { print $3 }')
echo "| pyxy_tables | 7 signatures | $bytes | $bytes |"
