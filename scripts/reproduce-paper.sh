#!/usr/bin/env bash
# Reproduces the paper's results with fdi: the Section III system (Fig. 2) and the truss
# experiment with sensor sets A, B and C (Figs. 5-7). Writes the figures and a table that
# puts the paper's numbers beside fdi's into docs/reproduction.md.
#
#   scripts/reproduce-paper.sh [SEED]
#
# Needs the Rust toolchain and python3 (standard library only, for the table).
set -euo pipefail
cd "$(dirname "$0")/.."
seed=${1:-1}
cargo build --release -q -p fdi-cli
fdi=target/release/fdi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fig=docs/figures
mkdir -p "$fig"

echo "== Section III system (Fig. 2), exact model"
$fdi simulate smd --faulty --seed "$seed" --out "$work/smd.csv" --model-out "$work/smd-model.json" --truth-out "$work/smd-truth.json"
$fdi synthesize "$work/smd-model.json" --out "$work/smd-det.json" > "$work/smd-synth.txt"
$fdi monitor "$work/smd-det.json" "$work/smd.csv" --out "$work/smd-res.csv" --truth "$work/smd-truth.json" \
  --plot "$fig/fig2-section3.png" | tee "$work/smd-monitor.txt"

echo "== Truss: healthy and faulty records (50 s, 1 kHz, 1% sensor and force noise)"
$fdi simulate truss --seed "$seed" --out "$work/healthy.csv"
$fdi simulate truss --faulty --seed "$((seed + 1))" --out "$work/faulty.csv" --truth-out "$work/truth.json"
$fdi simulate truss --seed "$((seed + 2))" --out "$work/healthy2.csv"
for set in A B C; do
  case $set in A) outs=a1,a4; figure=5 ;; B) outs=a2,a3; figure=6 ;; C) outs=a2,a4; figure=7 ;; esac
  echo "== Sensor set $set ($outs), Fig. $figure"
  $fdi identify "$work/healthy.csv" --inputs u1,u2 --outputs "$outs" --order 160 --out "$work/model-$set.json" > "$work/id-$set.txt"
  head -1 "$work/id-$set.txt"
  # Thresholds from a second healthy record, so that the figures and the table show alarms.
  $fdi synthesize "$work/model-$set.json" --calibrate "$work/healthy2.csv" --min-contrast 0 --out "$work/cal-$set.json" > /dev/null
  $fdi monitor "$work/cal-$set.json" "$work/faulty.csv" --out "$work/res-$set.csv" --truth "$work/truth.json" \
    --events "$work/ev-$set.json" --plot "$fig/fig$figure-set-$set.png" | tee "$work/monitor-$set.txt"
done

echo "== Beyond the paper: partial faults, sized by the delivered-fraction test"
$fdi simulate truss --seed "$((seed + 3))" --seconds 60 --fault u1:5-15:0.5 --fault u2:20-30:0.75 \
  --fault u1:35-45:0.9 --fault u1:50-52:-1 --out "$work/partial.csv" --truth-out "$work/partial-truth.json"
for set in A B C; do
  extra=()
  if [ "$set" = A ]; then extra=(--plot "$fig/partial-set-A.png"); fi
  $fdi monitor "$work/cal-$set.json" "$work/partial.csv" --out "$work/pres-$set.csv" --events "$work/pev-$set.json" \
    --truth "$work/partial-truth.json" "${extra[@]}" > /dev/null
done

python3 - "$work" "$seed" > docs/reproduction.md <<'PY'
import json, sys, re
work, seed = sys.argv[1], sys.argv[2]
def separation(path):
    rows = {}
    for line in open(path):
        m = re.match(r"^(u\d)\s+([-+0-9.e]+)\s+([-+0-9.e]+)\s+([-+0-9.e]+)\s+([-+0-9.e]+)\s+(.*)$", line.strip())
        if m and "failures" in line or (m and "NOT" in line):
            rows[m.group(1)] = (float(m.group(2)), float(m.group(4)), float(m.group(5)))
    return rows
truth = json.load(open(f"{work}/truth.json"))
fe = [m["frequency_hz"] for m in truth["modes"] if m["horizontal_bending"]][:2]
print("# The paper's results, reproduced by fdi\n")
print(f"Made by `scripts/reproduce-paper.sh {seed}`; rerun it to regenerate this page and the figures.")
print("Simulated records (the paper's are measured): the truss is fdi's finite-element model")
print("(`crates/testbeds/src/truss.rs`), 50 s at 1 kHz, 1% accelerometer and force-transducer")
print("noise; the faulty run switches shaker 1 off for 20-40 s and shaker 2 off for 10-15 s and 30-40 s.")
print("The model of each sensor set is identified from the healthy record alone (OKID + ERA, 160 states,")
print("fdi's default observer order 1000 and Hankel size); its detectors' thresholds come from a second")
print("healthy record (`synthesize --calibrate`). Sensor sets (the paper's): A = a1, a4 (bays 4 and 8,")
print("collinear with the shakers), B = a2, a3 (bays 5 and 6), C = a2, a4 (bays 5 and 8).\n")
print("| sensor set | outputs | spectral radius | unstable modes | modes |")
print("|---|---|---|---|---|")
for s, outs in zip("ABC", ("a1, a4", "a2, a3", "a2, a4")):
    model = json.load(open(f"{work}/model-{s}.json"))
    ident = model["identification"]
    unstable = sum(1 for m in ident["modes"] if m["damping_ratio"] <= 0)
    print(f"| {s} | {outs} | {ident['spectral_radius']:.6f} | {unstable} | {len(ident['modes'])} |")
radii = [json.load(open(f"{work}/model-{s}.json"))["identification"]["spectral_radius"] for s in "ABC"]
if all(r < 1 for r in radii):
    print("\nAll three models are stable (spectral radius below 1).\n")
else:
    print("\nA spectral radius at or above 1 means some identified modes grow (noise modes the inputs do")
    print("not excite): harmless to the detectors, which are finite impulse responses, but such a model")
    print("is not for simulation.\n")
print("`fdi design` chooses the settings for detection instead of fixing n = 160 (see the guide).\n")
print("## Identified first horizontal bending modes (Hz)\n")
print("| sensor set | paper (identified) | FE model | fdi (identified) | fdi vs FE |")
print("|---|---|---|---|---|")
paper = [13.1, 61.3]
for s in "ABC":
    model = json.load(open(f"{work}/model-{s}.json"))
    ident = [m["frequency_hz"] for m in model["identification"]["modes"]]
    for k, f in enumerate(fe):
        near = min(ident, key=lambda x: abs(x - f))
        print(f"| {s} | {paper[k]} | {f:.3f} | {near:.3f} | {100*(near-f)/f:+.3f}% |")
print("\n## Residuals: each shaker's level while off against its largest value while it runs\n")
print("The paper shows the residuals as figures (Figs. 5-7: \"each scalar function independently generates")
print("nonzero error signal corresponding to the correct failure instants\"); fdi's figures are below and")
print("the table gives the numbers: RMS of the residual inside the off-intervals over its largest")
print("absolute value while the shaker runs (samples whose horizon window touches an off-interval are")
print("in neither class). The residuals' scales differ between panels and sets (Fig. 6's u2 reaches")
print("thousands where u1 stays in the hundreds): each residual is in the outputs' units, and a failure")
print("shows at the size of its signature, the actuator's command through its detector, which depends")
print("on how strongly that shaker drives that set's sensors. Compare each panel with its own healthy")
print("level: the ratio column.\n")
print("| record | actuator | RMS while failed | max while healthy | ratio | figure |")
print("|---|---|---|---|---|---|")
for name, path, figure in [("Section III (Fig. 2)", "smd-monitor.txt", "figures/fig2-section3.png")] + [
        (f"truss, set {s} (Fig. {f})", f"monitor-{s}.txt", f"figures/fig{f}-set-{s}.png") for s, f in zip("ABC", (5, 6, 7))]:
    for act, (rms_f, max_h, ratio) in sorted(separation(f"{work}/{path}").items()):
        print(f"| {name} | {act} | {rms_f:.3e} | {max_h:.3e} | {ratio:.3g} | [png]({figure}) |")
print("\n### Alarms on the faulty record (thresholds from the second healthy record)\n")
print("| set | actuator | threshold | alarms (start-end s) |")
print("|---|---|---|---|")
for s in "ABC":
    ev = json.load(open(f"{work}/ev-{s}.json"))
    for act in ev["actuators"]:
        spans = ", ".join(f"{a['start']:.3f}-{a['end']:.3f}" if a["end"] is not None else f"{a['start']:.3f}-" for a in act["alarms"])
        print(f"| {s} | {act['name']} | {act['threshold']:.3e} | {spans or 'none'} |")
print("\nThe truth: shaker 1 (u1) off 20-40 s, shaker 2 (u2) off 10-15 s and 30-40 s.")
print("\n## Beyond the paper: partial faults\n")
print("A 60 s record in which shaker 1 delivers 50% of its command for 5-15 s, shaker 2 75% for")
print("20-30 s, shaker 1 90% for 35-45 s and shaker 1 is reversed for 50-52 s; the detectors of each")
print("set calibrated on a second healthy record (`synthesize --calibrate`). Per alarm of")
print("`monitor --events`: its start and end, and the delivered fraction with its 95% interval.\n")
print("| set | fault (truth) | alarm start-end (s) | delivered | 95% interval | explained |")
print("|---|---|---|---|---|---|")
truth_p = json.load(open(f"{work}/partial-truth.json"))["faults"]
for s in "ABC":
    ev = json.load(open(f"{work}/pev-{s}.json"))
    for f in truth_p:
        hits = [a for act in ev["actuators"] if act["name"] == f["actuator"] for a in act["alarms"]
                if a["start"] < f["end"] and (a["end"] or 1e9) > f["start"]]
        for a in hits:
            lo, hi = a["delivered_ci"]
            print(f"| {s} | {f['actuator']} {f['delivered']:g} at {f['start']:g}-{f['end']:g} s | "
                  f"{a['start']:.3f}-{a['end']:.3f} | {a['delivered']:.3f} | [{lo:.3f}, {hi:.3f}] | {a['explained']:.2f} |")
        if not hits:
            print(f"| {s} | {f['actuator']} {f['delivered']:g} at {f['start']:g}-{f['end']:g} s | missed | | | |")
    others = sum(len(act["alarms"]) for act in ev["actuators"]) - len(truth_p)
    if others:
        print(f"| {s} | other alarms: {others} | | | | |")
print("\n![partial faults, set A](figures/partial-set-A.png)\n")
print("\n## Figures\n")
print("![Fig. 2](figures/fig2-section3.png)\n")
for s, f in zip("ABC", (5, 6, 7)):
    print(f"![Fig. {f}, set {s}](figures/fig{f}-set-{s}.png)\n")
PY
echo "wrote docs/reproduction.md and $fig/"
