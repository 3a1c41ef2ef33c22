#!/usr/bin/env python3
"""Side-by-side on real, ill-conditioned records: fdi against mdof 0.0.23's OKID + ERA on the
painter-street earthquake records (three ground inputs g3, g17, g20; three deck outputs d7,
d9, d4; 100-200 Hz, 30-60 s).

Equal settings for both tools on each record: fdi's default observer order l for that
record, Hankel l/2 x l/2 blocks (mdof's ERA needs at most l Markov parameters), fdi's default
model order (at most what that Hankel matrix holds), the records taken to start at rest
(mdof's zero padding: fdi --from-rest) and one sweep at the records' rate (--single-band).
fdi is also timed at the same settings with its orthogonal solve (--solver orthogonal, the
path it took on these records before the spectral solve) and at its own defaults (the whole
job, low band included).

Run by scripts/compare-real.sh, which sets up the virtual environment. Prints markdown.
"""
import glob, json, os, subprocess, sys, tempfile, time

FDI, DATA = sys.argv[1], sys.argv[2]
INPUTS, OUTPUTS = "g3,g17,g20", "d7,d9,d4"

MDOF = """
import numpy as np, mdof.markov, mdof.realize, time, json
d = np.genfromtxt({path!r}, delimiter=',', names=True)
u = np.vstack([d[c] for c in {inputs!r}.split(',')])
y = np.vstack([d[c] for c in {outputs!r}.split(',')])
t = time.perf_counter()
H = mdof.markov.okid(u, y, m={l})
t_okid = time.perf_counter() - t
t = time.perf_counter()
A, B, C, D = mdof.realize.era(H, no={k}, nc={k}, order={n})
t_era = time.perf_counter() - t
print(json.dumps({{"okid": t_okid, "era": t_era}}))
"""


def run(cmd):
    """Runs a command, returns (wall s, peak RSS MB, stdout)."""
    t = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{cmd[0]} failed: {p.stderr[-2000:]}")
    rss = int(p.stderr.strip().splitlines()[-1]) / 1024
    return wall, rss, p.stdout


def best(cmd, repeat=2):
    """The fastest of `repeat` runs (wall s, peak RSS MB, stdout)."""
    return min((run(cmd) for _ in range(repeat)), key=lambda x: x[0])


def main():
    work = tempfile.mkdtemp()
    rows = []
    for path in sorted(glob.glob(os.path.join(DATA, "*.csv"))):
        name = os.path.basename(path)
        base = [FDI, "--quiet", "identify", path, "--inputs", INPUTS, "--outputs", OUTPUTS]
        out = os.path.join(work, "m.json")
        default = best(base + ["--out", out])
        s = json.load(open(out))["identification"]["settings"]
        l = s["observer_order"]
        k = l // 2
        n = min(s["order"], 3 * k - 2)
        n -= n % 2
        equal = ["--observer-order", str(l), "--alpha", str(k), "--beta", str(k), "--order", str(n),
                 "--from-rest", "--single-band"]
        spectral = best(base + equal + ["--out", out])
        solver = json.load(open(out))["identification"]["settings"]["solver"]
        orthogonal = best(base + equal + ["--solver", "orthogonal", "--out", out])
        src = MDOF.format(path=path, inputs=INPUTS, outputs=OUTPUTS, l=l, k=k, n=n)
        mdof = run([sys.executable, "-c", src])
        st = json.loads(mdof[2].strip().splitlines()[-1])
        rows.append(dict(name=name, l=l, k=k, n=n, solver=solver, gram=s["gram_condition"],
                         spectral=spectral, orthogonal=orthogonal, default=default, mdof=mdof,
                         stages=st["okid"] + st["era"], okid=st["okid"]))

    print("## Real records: the painter-street overpass\n")
    print(f"Made by `scripts/compare-real.sh` on {os.cpu_count()} cores ({cpu()}): each record of "
          "`../shared/data/painter-street/` (three ground inputs, three deck outputs), fdi against "
          "mdof 0.0.23 at equal settings: fdi's default observer order `l` for the record, Hankel "
          "`l/2 x l/2` blocks, fdi's default order (at most what that Hankel matrix holds), records "
          "taken to start at rest (`--from-rest`, mdof's zero padding), one sweep at the records' "
          "rate (`--single-band`). fdi times are whole CLI runs (CSV parse, OKID, ERA, the "
          "stabilization sweep and physical modes, fit; the faster of two); mdof's are its OKID + "
          "ERA stages as its process timed them (its whole process, Python start and imports "
          "included, in brackets).\n")
    print("| record | l, Hankel, n | Gram condition | fdi (s) | solve | fdi `--solver orthogonal` (s) | fdi defaults, whole job (s) | mdof OKID + ERA (s) | mdof / fdi |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['name']} | {r['l']}, {r['k']} x {r['k']}, {r['n']} | {r['gram']:.1e} | "
              f"{r['spectral'][0]:.2f} | {r['solver']} | {r['orthogonal'][0]:.2f} | {r['default'][0]:.2f} | "
              f"{r['stages']:.2f} ({r['mdof'][0]:.2f}) | {r['stages'] / r['spectral'][0]:.1f} |")
    worst = min(r["stages"] / r["spectral"][0] for r in rows)
    print(f"\nAt equal settings fdi is {worst:.1f} times faster than mdof's OKID + ERA stages or more "
          f"on every record (criterion: 10): {'yes' if worst >= 10 else 'NO'}. Against its own "
          "orthogonal solve, the spectral solve is "
          f"{min(r['orthogonal'][0] / r['spectral'][0] for r in rows):.1f}-"
          f"{max(r['orthogonal'][0] / r['spectral'][0] for r in rows):.1f} times faster.\n")


def cpu():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


if __name__ == "__main__":
    main()
