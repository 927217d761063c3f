#!/bin/sh
# Fuzzes one target at nice 19 for SECS seconds of wall-clock time in total:
#   fuzz/run_fuzz.sh TARGET [SECS=2100] [BIN_DIR=target/x86_64-unknown-linux-gnu/release]
# Work corpus in work/TARGET (ignored), seeded from seeds/, corpus/ and regressions/; findings in
# artifacts/TARGET; log in work/TARGET.log. On a shared, busy machine a nice-19 process can be
# starved past libFuzzer's 1 s wall-clock timeout: each timeout input is replayed alone three
# times, and only if it is still slow (> 250 ms) does the run stop; otherwise it is moved to
# artifacts/TARGET/spurious/ and fuzzing resumes.
t=$1
secs=${2:-2100}
bin=${3:-target/x86_64-unknown-linux-gnu/release}/$t
cd "$(dirname "$0")" || exit 1
mkdir -p work/$t artifacts/$t/spurious seeds/$t corpus/$t regressions/$t
start=$(date +%s)
log=work/$t.log
echo "start $(date -u +%FT%TZ) target $t for $secs s with $bin" >> $log
while :; do
  left=$((secs - ($(date +%s) - start)))
  [ $left -le 5 ] && break
  nice -n 19 $bin work/$t seeds/$t corpus/$t regressions/$t -timeout=1 -rss_limit_mb=1024 -max_len=65536 \
    -max_total_time=$left -print_final_stats=1 -artifact_prefix=artifacts/$t/ >> $log 2>&1
  found=$(ls artifacts/$t/ | grep -E '^(crash|timeout|oom|leak|slow-unit)-' | head -1)
  [ -z "$found" ] && continue
  case $found in
    timeout-*)
      ms=$(nice -n 19 $bin -runs=3 artifacts/$t/$found 2>&1 | sed -n 's/.* in \([0-9]*\) ms$/\1/p' | sort -n | tail -1)
      if [ -n "$ms" ] && [ "$ms" -le 250 ]; then
        echo "spurious timeout $found: replays in $ms ms" >> $log
        mv artifacts/$t/$found artifacts/$t/spurious/
        continue
      fi
      echo "REAL timeout $found: replays in ${ms:-?} ms" >> $log ;;
    *) echo "FINDING $found" >> $log ;;
  esac
  break
done
echo "end $(date -u +%FT%TZ) after $(( $(date +%s) - start )) s" >> $log
