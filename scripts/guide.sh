#!/usr/bin/env bash
# Runs the commands of docs/guide.md (the truss from raw records to alarms) and writes its
# figures into docs/figures/. Rerun after changing fdi so that the guide shows what fdi does.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p fdi-cli
fdi=$PWD/target/release/fdi
fig=$PWD/docs/figures
repo=$PWD
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
# 1. Records: two healthy runs and a test run with the shakers switched off.
$fdi simulate truss --seed 1 --out healthy.csv
$fdi simulate truss --seed 3 --out healthy2.csv
$fdi simulate truss --seed 2 --faulty --out test.csv --truth-out truth.json
# 2. The short path: a calibrated detector from both healthy runs, settings searched.
$fdi design healthy.csv healthy2.csv --inputs u1,u2 --outputs a1,a4 --out designed.json --model-out designed-model.json --plot "$fig/guide-design.png"
$fdi monitor designed.json test.csv --out residuals-designed.csv --events events-designed.json --truth truth.json
# 3. By hand: a model from the first healthy run alone, with the picture to check the order.
$fdi identify healthy.csv --inputs u1,u2 --outputs a1,a4 --order 160 --plot "$fig/guide-identify.png" --out model.json
# 4. Detectors, with thresholds calibrated on the second healthy run.
$fdi synthesize model.json --calibrate healthy2.csv --out detector.json
# 5. The test run: residuals, alarms, a plot with the true fault intervals shaded.
$fdi monitor detector.json test.csv --out residuals.csv --events events.json --truth truth.json --plot "$fig/guide-residuals.png"
cat events.json
# 6. How much force: a test run with partial faults, sized by the delivered-fraction test.
$fdi simulate truss --seed 4 --seconds 60 --fault u1:5-15:0.5 --fault u2:20-30:0.75 --fault u1:35-45:0.9 --fault u1:50-52:-1 --out partial.csv --truth-out partial-truth.json
$fdi monitor detector.json partial.csv --out residuals2.csv --events events2.json --delivered delivered.csv --truth partial-truth.json --plot "$fig/guide-delivered.png"
cat events2.json
# 6b. The structure changes: every frequency 1% lower, shaker 2 at half force; without and with the drift tracked.
$fdi simulate truss --seed 5 --frequency-scale 0.99 --fault u2:30-40:0.5 --out warm.csv --truth-out warm-truth.json
$fdi monitor detector.json warm.csv --out residuals-off.csv --events events-off.json --drift off
$fdi monitor detector.json warm.csv --out residuals-on.csv --events events-on.json --structure scale.csv --truth warm-truth.json --plot "$fig/guide-drift.png"
cat events-on.json
# Damage: the root longeron under the shakers at 70%, shaker 2 at half force.
$fdi simulate truss --seed 6 --damage 45:0.7 --fault u2:30-40:0.5 --out damaged.csv --truth-out damaged-truth.json
$fdi monitor detector.json damaged.csv --out residuals-d.csv --events events-d.json
# Two days: design learns from one run and scores on a 2% softer one; a third run.
$fdi simulate truss --seed 11 --out day1.csv
$fdi simulate truss --seed 12 --frequency-scale 0.98 --out day2.csv
$fdi design day1.csv day2.csv --inputs u1,u2 --outputs a1,a4 --out two-days.json
$fdi simulate truss --seed 14 --fault u2:30-40:0.5 --out day3.csv
$fdi monitor two-days.json day3.csv --out r3.csv --events e3.json
# 8. A real actuator: the shake table's records (fixtures/shake-table-3story), designed on two
# at 30 Hz, a third (the sweep at amplitude 1.5) monitored with its recorded input doubled
# over 20-30 s.
table=$repo/fixtures/shake-table-3story
$fdi design "$table/flexible_3story__Sine_1p0.csv" "$table/flexible_3story__Northridge.csv" --inputs u_g_ax --outputs y_f1_ax,y_f2_ax,y_f3_ax --resample 30 --out table.json
awk -F, 'BEGIN { OFS = "," } NR > 1 && $1 >= 20 && $1 < 30 { $2 = 2 * $2 } { print }' "$table/flexible_3story__Sine_1p5.csv" > doubled.csv
$fdi monitor table.json doubled.csv --out table-residuals.csv --events table-events.json --plot "$fig/guide-shake-table.png"
cat table-events.json
# 9. A real bridge: the Meloland overpass (fixtures/meloland-overpass), designed on two
# earthquakes, a third monitored with its recorded input doubled over 20-40 s.
bridge=$repo/fixtures/meloland-overpass
$fdi design "$bridge/Calexico_22May2010.csv" "$bridge/borregosprings_10jun2016_37374687.csv" --inputs ch11 --outputs ch05,ch07,ch09 --out bridge.json
awk -F, 'BEGIN { OFS = "," } NR > 1 && $1 >= 20 && $1 < 40 { $2 = 2 * $2 } { print }' "$bridge/Calexico_20Nov2008.csv" > bridge-doubled.csv
$fdi monitor bridge.json bridge-doubled.csv --out bridge-residuals.csv --events bridge-events.json --plot "$fig/guide-meloland.png"
cat bridge-events.json
