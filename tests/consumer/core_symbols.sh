#!/bin/sh
# The installed package is only the product: its libmotiondb defines none of the functions the
# measurement library (motiondb_eval: evaluation, plots, generator) defines, and no header of
# include/motiondb/eval/ is installed. Usage: core_symbols.sh PREFIX EVAL_LIBRARY
set -eu
prefix=$1
eval_library=$2
core=$(find "$prefix" -name 'libmotiondb.a' -o -name 'libmotiondb.so' | head -n 1)
test -n "$core"
defined() {  # the external code symbols a library defines (strong ones: inline copies excluded)
  nm --defined-only --extern-only "$1" 2>/dev/null | awk '$2 == "T" { print $3 }' | sort -u
}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
defined "$eval_library" > "$work/eval"
defined "$core" > "$work/core"
test "$(wc -l < "$work/eval")" -gt 50
both=$(comm -12 "$work/eval" "$work/core" | wc -l)
named=$(nm -C --defined-only "$core" | grep -c -E ' T motiondb::(evaluate_|run_grid|report_json|confusion_svg|finger_report|generate_gesture|plot_|segmentation_svg|fit_within_sets|synthesis_sweep)' || true)
headers=$(find "$prefix/include/motiondb" -path '*eval*' | wc -l)
echo "core: $(wc -l < "$work/core") symbols, eval: $(wc -l < "$work/eval"), in both: $both," \
  "evaluation names in core: $named, eval headers installed: $headers"
test "$both" -eq 0 && test "$named" -eq 0 && test "$headers" -eq 0
