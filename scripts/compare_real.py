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
import glob, json, os, sys, tempfile

from compare_python import cpu, run  # the same timing (wall clock, GNU time's peak RSS)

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
    lo = min(r["stages"] / r["spectral"][0] for r in rows)
    hi = max(r["stages"] / r["spectral"][0] for r in rows)
    lo_p = min(r["mdof"][0] / r["spectral"][0] for r in rows)
    print(f"\nfdi's whole identification (one process, the sweep of about 26 orders and the physical "
          f"modes included) is {lo:.1f}-{hi:.1f} times faster than mdof's OKID and ERA stages alone, "
          f"and at least {lo_p:.1f} times faster than mdof's process. The like-for-like figure, "
          "fdi's OKID + ERA stages against mdof's, is the criterion benchmark "
          "`cargo bench -p fdi-perf --bench real` (below). Against its own orthogonal solve, the "
          f"spectral solve makes the whole identification "
          f"{min(r['orthogonal'][0] / r['spectral'][0] for r in rows):.1f}-"
          f"{max(r['orthogonal'][0] / r['spectral'][0] for r in rows):.1f} times faster.")

if __name__ == "__main__":
    main()
