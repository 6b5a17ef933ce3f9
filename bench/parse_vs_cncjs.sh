#!/usr/bin/env bash
# ndcomp check (parse + resolve) against the cncjs gcode-parser npm package on the same
# generated 1,000,000-block five-axis program; peak memory from /usr/bin/time.
# Usage: bench/parse_vs_cncjs.sh [BUILD_DIR] [BLOCKS]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
blocks=${2:-1000000}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
command -v /usr/bin/time >/dev/null || { echo "needs /usr/bin/time (Debian package time)"; exit 1; }
python3 bench/gen_program.py "$blocks" "$work/prog.nc"
size=$(stat -c %s "$work/prog.nc")
echo "program: $blocks blocks, $size bytes"

best=999
for _ in 1 2 3; do
  /usr/bin/time -f "%e %M" -o "$work/t" "$build/programs/ndcomp" check "$work/prog.nc" >/dev/null
  read -r secs kb < "$work/t"
  best=$(python3 -c "print(min($best, $secs))")
done
echo "ndcomp check: best of 3 ${best} s, peak RSS ${kb} KiB ($(python3 -c "print(round($kb*1024/$size, 2))")x file size)"
echo "ndcomp blocks/s (whole command, incl. reading): $(python3 -c "print(round($blocks/$best))")"

(cd "$work" && npm init -y >/dev/null && npm install --silent gcode-parser >/dev/null 2>&1) || {
  echo "npm install gcode-parser failed: no comparison"; exit 0; }
cat > "$work/parse.js" <<'JS'
const { parseFile } = require('gcode-parser');
const start = process.hrtime.bigint();
parseFile(process.argv[2], (err, results) => {
  if (err) { console.error(err); process.exit(1); }
  const s = Number(process.hrtime.bigint() - start) / 1e9;
  console.log(`${s.toFixed(3)} ${results.length}`);
});
JS
read -r js lines < <(cd "$work" && node parse.js "$work/prog.nc")
echo "cncjs gcode-parser (node $(node --version)): $js s for $lines lines"
echo "ratio: ndcomp is $(python3 -c "print(round($js/$best, 1))")x faster"
