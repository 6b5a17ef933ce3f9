#!/usr/bin/env bash
# The report of the shipped S-path as a person sees it: compensated, reported, rendered in
# headless Chromium without network. Checks that the page refers to nothing outside itself,
# that the rendered DOM holds every plot as SVG, that the screenshot and the --png images are
# not blank, and that the same inputs give the same page byte for byte.
# Usage: browser_test.sh NDCOMP_EXE SOURCE_DIR
set -euo pipefail
ndcomp=$1 source=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$source"
"$ndcomp" compensate examples/s-path.nc --iterations 2 -o "$work/c.nc" --summary "$work/c.json" -q
mkdir "$work/png"
report=("$ndcomp" report --original examples/s-path.nc --compensated "$work/c.nc" --compensation "$work/c.json" -q)
"${report[@]}" -o "$work/r.html" --png "$work/png"
"${report[@]}" -o "$work/again.html"
cmp "$work/r.html" "$work/again.html"
if grep -n -E -i 'https?://|src=|url\(|<link|<script' "$work/r.html" | head -3 | grep .; then
  echo "the page refers to something outside itself" >&2
  exit 1
fi
chrome=(chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run
        --disable-background-networking --disable-component-update --disable-sync
        --host-resolver-rules="MAP * ~NOTFOUND" --user-data-dir="$work/profile")
timeout 120 "${chrome[@]}" --dump-dom "file://$work/r.html" >"$work/dom.html" 2>"$work/chrome.log"
timeout 120 "${chrome[@]}" --window-size=1200,2400 --screenshot="$work/shot.png" "file://$work/r.html" \
  >>"$work/chrome.log" 2>&1
python3 - "$work" <<'PY'
import re, struct, sys, zlib
from pathlib import Path
work = Path(sys.argv[1])
plots = ["errors", "overlay", "chromatogram", "convergence", "following", "corrections"]

dom = (work / "dom.html").read_text()
for p in plots:
    m = re.search(r'<figure class="plot" id="plot-%s">(.*?)</figure>' % p, dom, re.S)
    assert m, f"plot {p} missing from the rendered page"
    body = m.group(1)
    assert "<svg" in body and body.count("<path") >= 10, f"plot {p} has no drawing"
for anchor in re.findall(r'href="#([^"]+)"', dom):
    assert f'id="{anchor}"' in dom, f"link to #{anchor} leads nowhere"
assert 'id="summary"' in dom and "ND error MAX" in dom and 'id="worst"' in dom

def pixels(path):
    """Decoded 8-bit RGB(A) rows of a PNG (the filters of the PNG specification undone)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name}: not a PNG"
    at, idat = 8, b""
    while at < len(data):
        n, kind = struct.unpack(">I4s", data[at:at + 8])
        chunk = data[at + 8:at + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", chunk[:10])
        elif kind == b"IDAT":
            idat += chunk
        at += 12 + n
    assert depth == 8 and colour in (2, 6), f"{path.name}: colour type {colour}, depth {depth}"
    bpp = 3 if colour == 2 else 4
    raw, stride, rows, prev = zlib.decompress(idat), w * bpp, [], bytearray(w * bpp)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 4:  # Paeth
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            else:  # None, Sub, Up, Average
                pred = (0, a, b, (a + b) // 2)[f]
            line[i] = (line[i] + pred) & 0xFF
        rows.append(bytes(line))
        prev = line
    return w, h, bpp, rows

def check_not_blank(path, least_share):
    w, h, bpp, rows = pixels(path)
    colours, inked = set(), 0
    for row in rows[::2]:
        for x in range(0, w * bpp, bpp * 2):
            px = row[x:x + 3]
            colours.add(px)
            inked += px != b"\xff\xff\xff"
    share = inked / (len(rows[::2]) * len(range(0, w * bpp, bpp * 2)))
    assert len(colours) >= 20 and share >= least_share, f"{path.name}: blank ({len(colours)} colours, {share:.1%} inked)"
    print(f"{path.name}: {w}x{h}, {len(colours)} colours, {share:.1%} not white")

check_not_blank(work / "shot.png", 0.05)
for p in plots:
    check_not_blank(work / "png" / f"{p}.png", 0.02)
PY
