#!/usr/bin/env python3
"""Side-by-side: fdi against mdof 0.0.23's OKID + ERA and python-control 0.10's markov +
eigensys_realization, on two 50,000-sample records with 2 inputs and 2 outputs at 1 kHz:
a random 160-state lightly damped system, and the truss test bed (`fdi simulate truss`).

Run by scripts/compare-python.sh, which sets up the virtual environment. Prints markdown.
Each tool runs in its own process, timed with wall clock and measured for peak RSS by GNU
time; each process also times its own stages.
"""
import json, os, subprocess, sys, tempfile, time
import numpy as np

FDI = sys.argv[1]
L, ORDER, HANKEL, MARKOV = 200, 160, 100, 50
CONTROL_M = 2 * L + 1


def random_system(nx, r, q, dt, seed=7):
    """80 modes log-spaced 10-400 Hz, 1% damping; Gaussian B, C, D."""
    rng = np.random.default_rng(seed)
    a = np.zeros((nx, nx))
    modes = nx // 2
    freqs = [10.0 * 40.0 ** (k / (modes - 1)) for k in range(modes)]
    for k, f in enumerate(freqs):
        w, z = 2 * np.pi * f, 0.01
        re, im = -z * w * dt, w * dt * np.sqrt(1 - z * z)
        m = np.exp(re)
        a[2*k:2*k+2, 2*k:2*k+2] = m * np.array([[np.cos(im), -np.sin(im)], [np.sin(im), np.cos(im)]])
    return a, rng.standard_normal((nx, r)), rng.standard_normal((q, nx)), rng.standard_normal((q, r)), rng, freqs


def markov(a, b, c, d, count):
    out, akb = [d], b.copy()
    for _ in range(1, count):
        out.append(c @ akb)
        akb = a @ akb
    return np.array(out)


def frequencies(a, dt):
    """Natural frequencies (Hz) of the oscillatory modes of a discrete A."""
    lam = np.linalg.eigvals(a)
    lam = lam[(lam.imag > 0) & (np.abs(lam) > 0)]
    return np.abs(np.log(lam)) / (2 * np.pi * dt)


def found(a, dt, true_f):
    ident = frequencies(a, dt)
    if len(ident) == 0:
        return 0
    return sum(1 for f in true_f if np.min(np.abs(ident - f)) / f < 0.01)


def run(cmd):
    """Runs a command, returns (wall s, peak RSS MB, stdout)."""
    t = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{cmd[0]} failed: {p.stderr[-2000:]}")
    rss = int(p.stderr.strip().splitlines()[-1]) / 1024
    return wall, rss, p.stdout


def err(got, exact):
    return max(np.linalg.norm(got[k] - exact[k]) for k in range(MARKOV + 1)) / max(
        np.linalg.norm(e) for e in exact[:MARKOV + 1])


MDOF = """
import numpy as np, mdof.markov, mdof.realize, time, json
u = np.load('{w}/u.npy'); y = np.load('{w}/y.npy')
t = time.perf_counter()
H = mdof.markov.okid(u, y, m={L})
t_okid = time.perf_counter() - t
t = time.perf_counter()
A, B, C, D = mdof.realize.era(H, no={K}, nc={K}, order={N})
t_era = time.perf_counter() - t
np.save('{w}/mdof-markov.npy', np.moveaxis(H, 2, 0)); np.save('{w}/mdof-a.npy', A)
print(json.dumps({{"okid": t_okid, "era": t_era}}))
"""

CORRECTED = """
import numpy as np, mdof.realize, time, json
u = np.load('{w}/u.npy'); y = np.load('{w}/y.npy'); m = {L}
t = time.perf_counter()
q, nt = u.shape; p = y.shape[0]
V = np.zeros((m+1, nt, q+p))
for i in range(m+1):
    V[i, -(nt-i):, :q] = u[:, :nt-i].T
    V[i, -(nt-i):, -p:] = y[:, :nt-i].T
V = V.transpose((1, 0, 2)).reshape((nt, (m+1)*(q+p))).T
V = np.delete(V, slice(q, q+p), axis=0)
Yb = y @ np.linalg.pinv(V, rcond=1e-15)
D = Yb[:, :q]
Y1 = [Yb[:, q+(q+p)*i: q+(q+p)*i+q] for i in range(m)]
Y2 = [Yb[:, q+(q+p)*i+q: q+(q+p)*(i+1)] for i in range(m)]
H = [D]
for k in range(1, m+1):
    h = Y1[k-1].copy()
    for i in range(1, k+1):
        h += Y2[i-1] @ H[k-i]
    H.append(h)
H = np.array(H)
t_okid = time.perf_counter() - t
t = time.perf_counter()
A, B, C, D = mdof.realize.era(np.moveaxis(H, 0, 2), no={K}, nc={K}, order={N})
t_era = time.perf_counter() - t
np.save('{w}/corrected-markov.npy', H); np.save('{w}/corrected-a.npy', A)
print(json.dumps({{"okid": t_okid, "era": t_era}}))
"""

CONTROL = """
import numpy as np, control, time, json
u = np.load('{w}/u.npy'); y = np.load('{w}/y.npy')
t = time.perf_counter()
H = np.asarray(control.markov(y, u, m={M}))
t_okid = time.perf_counter() - t
H = H.reshape(y.shape[0], u.shape[0], -1)
t = time.perf_counter()
sys, S = control.eigensys_realization(H, {N}, m={K}, n={K})
t_era = time.perf_counter() - t
np.save('{w}/control-markov.npy', np.moveaxis(H, 2, 0)); np.save('{w}/control-a.npy', sys.A)
print(json.dumps({{"okid": t_okid, "era": t_era}}))
"""


def compare(title, u, y, exact, true_f, dt, inputs, outputs):
    """Runs every tool on one record (u: N x r, y: N x q); returns table rows."""
    n_samples = u.shape[0]
    work = tempfile.mkdtemp()
    data = os.path.join(work, "data.csv")
    names = ["t"] + inputs + outputs
    np.savetxt(data, np.column_stack([np.arange(n_samples) * dt, u, y]), delimiter=",",
               header=",".join(names), comments="", fmt="%.17g")
    np.save(os.path.join(work, "u.npy"), u.T)
    np.save(os.path.join(work, "y.npy"), y.T)
    rows = []
    fdi_cmd = [FDI, "--quiet", "identify", data, "--inputs", ",".join(inputs), "--outputs",
               ",".join(outputs), "--order", str(ORDER), "--observer-order", str(L)]
    # One untimed run first, so that no timed run reads the record cold.
    run(fdi_cmd + ["--out", os.path.join(work, "warm.json")])
    for extra, label in ((["--from-rest"], "`--from-rest` (mdof's assumption: the record starts at rest)"),
                         ([], "default (nothing assumed before the record)")):
        out = os.path.join(work, "m.json")
        wall, rss, _ = run(fdi_cmd + ["--out", out] + extra)
        m = json.load(open(out))
        fa = np.array(m["a"])
        e = err(np.array(m["identification"]["system_markov"]), exact)
        rows.append(dict(tool=f"fdi identify, {label}: OKID l = {L} + ERA n = {ORDER} + modes + fit, "
                              "whole CLI run incl. CSV parse", wall=wall, rss=rss, stages="-",
                         err=e, found=found(fa, dt, true_f), okid=wall))
    for code, name, tag in ((MDOF, f"mdof 0.0.23 markov.okid (m = {L}) + realize.era", "mdof"),
                            (CORRECTED, "mdof's least squares, corrected recovery, + mdof realize.era", "corrected"),
                            (CONTROL, f"python-control 0.10.1 markov (m = {CONTROL_M}, no observer) + eigensys_realization", "control")):
        src = code.format(w=work, L=L, K=HANKEL, N=ORDER, M=CONTROL_M)
        wall, rss, stdout = run([sys.executable, "-c", src])
        st = json.loads(stdout.strip().splitlines()[-1])
        h = np.load(os.path.join(work, f"{tag}-markov.npy"))
        a = np.load(os.path.join(work, f"{tag}-a.npy"))
        rows.append(dict(tool=name, wall=wall, rss=rss, stages=f"{st['okid']:.2f} + {st['era']:.2f}",
                         err=err(h, exact), found=found(a, dt, true_f), okid=st["okid"]))
    return title, rows, len(true_f)


def main():
    dt = 1e-3
    n, r, q, nx = 50_000, 2, 2, 160
    a, b, c, d, rng, true_f = random_system(nx, r, q, dt)
    u = rng.standard_normal((n, r))
    x = np.zeros(nx)
    y = np.zeros((n, q))
    for k in range(n):
        y[k] = c @ x + d @ u[k]
        x = a @ x + b @ u[k]
    y += 0.01 * y.std(axis=0) * rng.standard_normal(y.shape)
    cases = [compare(f"Random {nx}-state system (80 modes, 10-400 Hz, 1% damping, Gaussian B, C, D; "
                     "white inputs, 1% output noise; starts at rest)",
                     u, y, markov(a, b, c, d, MARKOV + 1), true_f, dt, ["u1", "u2"], ["y1", "y2"])]

    work = tempfile.mkdtemp()
    csv = os.path.join(work, "truss.csv")
    subprocess.run([FDI, "--quiet", "simulate", "truss", "--seed", "1", "--out", csv,
                    "--model-out", os.path.join(work, "truss.json"),
                    "--truth-out", os.path.join(work, "truth.json")], check=True)
    rec = np.genfromtxt(csv, delimiter=",", names=True)
    model = json.load(open(os.path.join(work, "truss.json")))
    outs = [model["outputs"].index(o) for o in ("a1", "a4")]
    ta, tb = np.array(model["a"]), np.array(model["b"])
    tc, td = np.array(model["c"])[outs], np.array(model["d"])[outs]
    # The modes the record holds: those of the test bed's discrete model (the FE modes up to
    # 500 Hz; the truth file also lists the ones above, which the model leaves out).
    truss_f = sorted(frequencies(ta, dt))
    ut = np.column_stack([rec["u1"], rec["u2"]])
    yt = np.column_stack([rec["a1"], rec["a4"]])
    cases.append(compare(f"Truss test bed (`fdi simulate truss --seed 1`: {len(ta)} states, {len(truss_f)} modes "
                         f"{truss_f[0]:.0f}-{truss_f[-1]:.0f} Hz, accelerometers a1, a4; band-limited shaker forces, 1% force and 1% sensor noise)",
                         ut, yt, markov(ta, tb, tc, td, MARKOV + 1), truss_f, dt, ["u1", "u2"], ["a1", "a4"]))

    print("## Against the Python tools\n")
    print(f"Made by `scripts/compare-python.sh` on {os.cpu_count()} cores ({cpu()}), {n:,} samples "
          "per record, 2 inputs, 2 outputs, 1 ms sampling, the same settings for every tool: "
          f"{L} observer Markov parameters, Hankel {HANKEL} x {HANKEL} blocks, order {ORDER}. Each tool "
          "runs in its own process; wall time and peak RSS (GNU time) are of the whole process, "
          "the stages (OKID or Markov least squares + ERA) as each process timed them.\n")
    print(f"Markov error: largest `||Y_k - Y_k,true||_F` over `k = 0..{MARKOV}`, over the largest "
          "`||Y_k,true||_F` (fdi: its OKID stage, the model file's `identification.system_markov`). "
          "Modes within 1%: true natural frequencies matched within 1% by an eigenvalue of the "
          f"tool's order-{ORDER} realization.\n")
    for title, rows, modes in cases:
        print(f"### {title}\n")
        print("| tool | wall time (s) | stages (s) | peak RSS (MB) | Markov error (first 50) | modes within 1% |")
        print("|---|---|---|---|---|---|")
        for w in rows:
            print(f"| {w['tool']} | {w['wall']:.2f} | {w['stages']} | {w['rss']:.0f} | {w['err']:.4e} | "
                  f"{w['found']} of {modes} |")
        rest, default, mdof, corr = rows[0], rows[1], rows[2], rows[3]
        wall = max(rest["wall"], default["wall"])
        rss = max(rest["rss"], default["rss"])
        print(f"\nfdi (the slower of its two runs, whole CLI) against mdof's OKID stage alone: "
              f"{mdof['okid'] / wall:.1f} times faster; against mdof's whole process: "
              f"{mdof['wall'] / wall:.1f} times faster, {mdof['rss'] / rss:.1f} times less memory. "
              f"Markov error relative to the corrected formula's: fdi `--from-rest` "
              f"{rest['err'] / corr['err'] - 1:+.1e} (the same least squares, the same assumption), "
              f"fdi default {default['err'] / corr['err'] - 1:+.2%}.\n")
        checks = [("fdi at least 30 times faster than mdof's OKID stage", mdof["okid"] / wall >= 30),
                  ("at most one twentieth of mdof's memory", rss * 20 <= mdof["rss"]),
                  ("Markov parameters, under mdof's assumption, as accurate as the corrected formula's "
                   "(to 1e-6 relative)", rest["err"] <= corr["err"] * (1 + 1e-6))]
        print("Criteria: " + "; ".join(f"{name}: {'yes' if ok else 'NO'}" for name, ok in checks) + ".\n")
    print("Notes:\n")
    print("- mdof 0.0.23's recovery loop (`for i in range(k-1)` where the sum needs `range(k)`) drops "
          "the term `Ybar2_k Y_1` from `Y_(k+1)`, so `Y_2 = C A B` and every later Markov parameter "
          "is wrong; its realization inherits that. The corrected row is the same least squares "
          "with the full sum `Y_k = Ybar1_k + sum_(i=1..k) Ybar2_i Y_(k-i)`.")
    print("- mdof and the corrected formula zero-pad the data matrix: they assume each record starts "
          "at rest, and so use all N samples as equations. fdi by default assumes nothing about "
          f"what came before a record and uses the N - l samples with a full history ({L} fewer "
          "here); `--from-rest` makes the zero-padded assumption and then solves the same least "
          "squares (the two agree to the solver's rounding). Both records here do start at rest.")
    print("- Wall times on a shared 2-core machine vary between runs (mdof's OKID stage took 15 to 35 s "
          "in different runs here); the ratios within one run, where every tool saw the same machine, "
          "are what the criteria use. fdi is run once untimed before its two timed runs, so neither reads the record cold.")
    print("- python-control's `markov` is a plain impulse-response least squares with no observer: "
          "it needs as many parameters as the impulse response is long, which for 1% damping at "
          "10 Hz is far more than 401; its truncation error is what the table shows.")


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
