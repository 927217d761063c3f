#!/bin/sh
# Runs one fuzz target at nice 19 for $2 seconds (default 2100): work corpus in work/TARGET
# (ignored), seeded from seeds/TARGET, corpus/TARGET and regressions/TARGET; findings in
# artifacts/TARGET; log in work/TARGET.log.
t=$1
secs=${2:-2100}
cd "$(dirname "$0")"
mkdir -p work/$t artifacts/$t seeds/$t corpus/$t regressions/$t
exec nice -n 19 ./target/x86_64-unknown-linux-gnu/release/$t work/$t seeds/$t corpus/$t regressions/$t \
  -timeout=1 -rss_limit_mb=1024 -max_len=65536 -max_total_time=$secs -print_final_stats=1 \
  -artifact_prefix=artifacts/$t/ > work/$t.log 2>&1
