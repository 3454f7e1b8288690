#!/bin/sh
# Makes the pictures of the README and the guide from the default job, so they show
# what the current code makes (nothing here is drawn by hand):
#   docs/images/cutsheet.png       the first cut sheet page of the panels' PDF
#   docs/images/node-types.svg     node types against the tolerance (report.node_types)
#   docs/images/angle-histogram.svg  triangle angles of the CP mesh (report.angles)
# Needs poppler-utils (pdftoppm, pdftotext). Run from anywhere: docs/make-pictures.sh
# (the 3D report's picture, docs/images/report-default.png, is made by the report's own test).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo build --release -p cpmesh
"${CARGO_TARGET_DIR:-target}/release/cpmesh" run --quiet --out "$work/default"
pdf="$work/default/fab/panels/cut_sheets.pdf"
pages=$(pdfinfo "$pdf" | awk '/^Pages:/ { print $2 }')
# The first page that carries panel ids is a sheet (report pages may come first).
page=1
while [ "$page" -le "$pages" ]; do
  if pdftotext -f "$page" -l "$page" "$pdf" - | grep -q '^P[0-9][0-9]*$'; then break; fi
  page=$((page + 1))
done
[ "$page" -le "$pages" ] || { echo "no cut sheet page in $pdf" >&2; exit 1; }
mkdir -p docs/images
pdftoppm -f "$page" -l "$page" -singlefile -png -scale-to 1400 "$pdf" docs/images/cutsheet
cp "$work/default/reports/node_types.svg" docs/images/node-types.svg
cp "$work/default/reports/angle_histogram.svg" docs/images/angle-histogram.svg
echo "docs/images: cutsheet.png (page $page of $pages), node-types.svg, angle-histogram.svg"
