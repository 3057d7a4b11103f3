#!/usr/bin/env bash
# Every HTML report opened in headless Chromium (the CI step; runs on its own too).
#
# 1. Installs what the check needs: Debian's chromium when /usr/bin/chromium is missing (as
#    root, non-interactive), and playwright-core pinned by scripts/report-check/package-lock.json
#    into target/report-check (no browser download: the check drives /usr/bin/chromium).
# 2. Writes the reports: `compare --report` for every shipped scenario into
#    target/ci-reports/<name>/, and target/ci-out/report.html, target/ci-reproduce/ and the
#    smoke campaign's target/ci-campaign/ when an earlier CI step has not already written them.
# 3. Runs scripts/check-reports.mjs with its self-test on all of them; screenshots go to
#    target/report-screenshots/. Extra arguments are more report files, directories or globs.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS

if [ ! -x /usr/bin/chromium ]; then
  if [ "$(id -u)" != 0 ]; then
    echo "error: /usr/bin/chromium is missing; install Debian's chromium package (as root)" >&2
    exit 1
  fi
  echo "installing Debian's chromium (log: target/report-check-apt.log)"
  mkdir -p target
  if ! { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; } \
    >target/report-check-apt.log 2>&1 </dev/null; then
    tail -n 40 target/report-check-apt.log >&2
    echo "error: installing chromium failed (log: target/report-check-apt.log)" >&2
    exit 1
  fi
fi

env_dir=target/report-check
if ! cmp -s scripts/report-check/package-lock.json "$env_dir/package-lock.json" ||
  [ ! -f "$env_dir/node_modules/playwright-core/package.json" ]; then
  mkdir -p "$env_dir"
  cp scripts/report-check/package.json scripts/report-check/package-lock.json "$env_dir/"
  (cd "$env_dir" && npm ci --no-audit --no-fund --loglevel=error </dev/null)
fi
installed=$SECONDS

cargo build -q --release -p xrudder-cli
xrudder=target/release/xrudder
rm -rf target/ci-reports
for scenario in scenarios/*.toml; do
  name=$(basename "$scenario" .toml)
  "$xrudder" compare "$scenario" --report --out "target/ci-reports/$name" >/dev/null
done
if [ ! -f target/ci-out/report.html ]; then
  "$xrudder" compare scenarios/paper-heading.toml --report --out target/ci-out >/dev/null
fi
if [ ! -d target/ci-reproduce ]; then
  "$xrudder" reproduce --scenarios scenarios --out target/ci-reproduce >/dev/null
fi
if [ ! -f target/ci-campaign/report.html ]; then
  "$xrudder" campaign campaigns/smoke.toml --out target/ci-campaign --force --quiet >/dev/null
fi

node scripts/check-reports.mjs --self-test target/ci-out/report.html \
  target/ci-out target/ci-reports target/ci-reproduce target/ci-campaign "$@"
echo "report check: $((SECONDS - start)) s in all, $((SECONDS - installed)) s without the installs"
