#!/bin/sh
# The options each command's --help lists (lines "  --name" or "  -x [ --name ]"), against the
# most issue 26 allows: index 15, evaluate and evaluate-fingers 25. Usage: help_counts.sh MOTIONDB
set -eu
motiondb=$1
status=0
for pair in index:15 evaluate:25 evaluate-fingers:25; do
  command=${pair%%:*}
  most=${pair##*:}
  count=$("$motiondb" "$command" --help | grep -c -E '^  (-[a-zA-Z] \[ )?--[a-z]')
  echo "$command --help: $count options (at most $most)"
  if [ "$count" -gt "$most" ]; then status=1; fi
done
exit $status
