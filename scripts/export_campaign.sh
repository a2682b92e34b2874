#!/usr/bin/env bash
# Copies the small, re-usable part of a pipeline output folder into the repository's data
# layout, so the calibration can be re-run without re-running the DEM:
#   bash scripts/export_campaign.sh campaign/ data/calibration/
# For each group G: DEST/G/runs/<run>/{profiles.csv,run.json} (profiles and provenance: resolved
# scene, seed, version, git revision), DEST/G/scene.toml, DEST/G/calibration/ and
# DEST/G/predictions/; DEST/campaign_report.md and campaign.toml. Checkpoints, final packings
# and per-run plots stay behind. Re-calibrate with: nlrheo calibrate DEST/G/runs/* -o out/
set -euo pipefail
src=${1:?pipeline output folder}; dest=${2:?destination folder}
[ -f "$src/pipeline.json" ] || { echo "export_campaign: $src has no pipeline.json (not a finished pipeline run)" >&2; exit 2; }
mkdir -p "$dest"
cp "$src/report.md" "$dest/campaign_report.md"
cp "$src/campaign.toml" "$src/pipeline.json" "$dest/"
for g in "$src"/*/; do
  g=${g%/}; name=$(basename "$g")
  [ -f "$g/scene.toml" ] || continue
  mkdir -p "$dest/$name/runs"
  cp "$g/scene.toml" "$dest/$name/"
  for r in "$g"/*/; do
    r=${r%/}
    [ -f "$r/run.json" ] || continue
    mkdir -p "$dest/$name/runs/$(basename "$r")"
    cp "$r/profiles.csv" "$r/run.json" "$dest/$name/runs/$(basename "$r")/"
  done
  for sub in calibration predictions; do
    [ -d "$g/$sub" ] && { rm -rf "$dest/$name/$sub"; cp -r "$g/$sub" "$dest/$name/$sub"; }
  done
done
echo "export_campaign: $src -> $dest"
