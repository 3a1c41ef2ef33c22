#!/usr/bin/env python3
"""Side-by-side: fdi against mdof 0.0.23's OKID and python-control 0.10's markov on one
50,000-sample record of a random 160-state lightly damped system (2 inputs, 2 outputs, 1 ms).

Run by scripts/compare-python.sh, which sets up the virtual environment. Prints markdown.
Each tool runs in its own process, timed with wall clock and measured for peak RSS.
"""
import json, os, resource, subprocess, sys, tempfile, time
import numpy as np

FDI = sys.argv[1]
N, R, Q, NX, DT, L = 50_000, 2, 2, 160, 1e-3, 200
MARKOV = 50

def system(seed=7):
    rng = np.random.default_rng(seed)
    a = np.zeros((NX, NX))
    modes = NX // 2
    for k in range(modes):
        f = 10.0 * 40.0 ** (k / (modes - 1))
        w, z = 2 * np.pi * f, 0.01
        re, im = -z * w * DT, w * DT * np.sqrt(1 - z * z)
        m = np.exp(re)
        a[2*k:2*k+2, 2*k:2*k+2] = m * np.array([[np.cos(im), -np.sin(im)], [np.sin(im), np.cos(im)]])
    return a, rng.standard_normal((NX, R)), rng.standard_normal((Q, NX)), rng.standard_normal((Q, R)), rng

def markov(a, b, c, d, count):
    out, akb = [d], b.copy()
    for _ in range(1, count):
        out.append(c @ akb)
        akb = a @ akb
    return np.array(out)

def run(cmd, **kw):
    """Runs a command, returns (wall s, peak RSS MB, stdout)."""
    t = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, capture_output=True, text=True, **kw)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{cmd[0]} failed: {p.stderr[-2000:]}")
    rss = int(p.stderr.strip().splitlines()[-1]) / 1024
    return wall, rss, p.stdout

def err(got, exact):
    return max(np.linalg.norm(got[k] - exact[k]) for k in range(MARKOV + 1)) / max(np.linalg.norm(e) for e in exact[:MARKOV + 1])

a, b, c, d, rng = system()
u = rng.standard_normal((N, R))
x = np.zeros(NX)
y = np.zeros((N, Q))
for k in range(N):
    y[k] = c @ x + d @ u[k]
    x = a @ x + b @ u[k]
y += 0.01 * y.std(axis=0) * rng.standard_normal(y.shape)
exact = markov(a, b, c, d, MARKOV + 1)
work = tempfile.mkdtemp()
data = os.path.join(work, "data.csv")
np.savetxt(data, np.column_stack([np.arange(N) * DT, u, y]), delimiter=",", header="t,u1,u2,y1,y2", comments="", fmt="%.17g")
np.save(os.path.join(work, "u.npy"), u.T)
np.save(os.path.join(work, "y.npy"), y.T)

rows = []
# fdi: OKID at l = 200 plus ERA at order 160 (Hankel 100 x 100 blocks, the default for l = 200).
wall, rss, _ = run([FDI, "--quiet", "identify", data, "--inputs", "u1,u2", "--outputs", "y1,y2", "--order", "160",
                    "--observer-order", str(L), "--out", os.path.join(work, "m.json")])
m = json.load(open(os.path.join(work, "m.json")))
fa, fb, fc, fd = (np.array(m[k]) for k in "abcd")
fdi_err = err(markov(fa, fb, fc, fd, MARKOV + 1), exact)
fdi_okid_err = err(np.array(m["identification"]["system_markov"]), exact)
true_f = sorted(10.0 * 40.0 ** (k / (NX // 2 - 1)) for k in range(NX // 2))
ident = [md["frequency_hz"] for md in m["identification"]["modes"]]
found = sum(1 for f in true_f if min(abs(g - f) / f for g in ident) < 0.01)
rows.append(("fdi identify (OKID l = 200 + ERA n = 160, whole CLI run incl. CSV parse and fit)", wall, rss, fdi_okid_err, f"{found} of {len(true_f)}"))

# mdof's OKID alone, and the same least squares with the corrected recovery.
mdof_code = f"""
import numpy as np, mdof.markov, sys
u = np.load('{work}/u.npy'); y = np.load('{work}/y.npy')
H = mdof.markov.okid(u, y, m={L})
np.save('{work}/mdof.npy', np.moveaxis(H, 2, 0))
"""
wall, rss, _ = run([sys.executable, "-c", mdof_code])
mdof_h = np.load(os.path.join(work, "mdof.npy"))
rows.append(("mdof 0.0.23 markov.okid (m = 200)", wall, rss, err(mdof_h, exact), "-"))

corrected_code = f"""
import numpy as np
u = np.load('{work}/u.npy'); y = np.load('{work}/y.npy'); m = {L}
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
np.save('{work}/corrected.npy', np.array(H))
"""
wall, rss, _ = run([sys.executable, "-c", corrected_code])
rows.append(("mdof's least squares with the corrected recovery (Y_k = Ybar1_k + sum_(i=1..k) Ybar2_i Y_(k-i))", wall, rss, err(np.load(os.path.join(work, "corrected.npy")), exact), "-"))

control_code = f"""
import numpy as np, control
u = np.load('{work}/u.npy'); y = np.load('{work}/y.npy')
H = control.markov(y, u, m=401)
np.save('{work}/control.npy', np.asarray(H))
"""
wall, rss, _ = run([sys.executable, "-c", control_code])
hc = np.load(os.path.join(work, "control.npy"))
# python-control returns (p, q, m); its first parameter is D.
hc = np.moveaxis(hc.reshape(Q, R, -1), 2, 0)
rows.append(("python-control 0.10 markov (m = 401, no observer)", wall, rss, err(hc, exact), "-"))

print("# Speed and accuracy against the Python tools\n")
print(f"Made by `scripts/compare-python.sh` on {os.cpu_count()} cores: one record of {N:,} samples, {R} inputs, {Q} outputs,")
print(f"1 ms sampling, of a random {NX}-state lightly damped system (80 modes, 10-400 Hz, 1% damping,")
print("Gaussian B, C, D), 1% output noise. Each tool runs in its own process; peak RSS by GNU time.")
print(f"Markov error: largest `||Y_k - Y_k,true||_F` over `k = 0..{MARKOV}`, over the largest `||Y_k,true||_F`.\n")
print("| tool | wall time (s) | peak RSS (MB) | Markov error (first 50) | modes within 1% |")
print("|---|---|---|---|---|")
for name, wall, rss, e, f in rows:
    print(f"| {name} | {wall:.2f} | {rss:.0f} | {e:.3e} | {f} |")
t_fdi, m_fdi = rows[0][1], rows[0][2]
t_mdof, m_mdof = rows[1][1], rows[1][2]
print(f"\nfdi / mdof: {t_mdof / t_fdi:.1f} times faster, {m_mdof / m_fdi:.1f} times less memory.")
print("mdof 0.0.23's recovery loop (`for i in range(k-1)` where the sum needs `range(k)`) drops the")
print("term `Ybar2_k Y_1` from `Y_(k+1)`, so `Y_2 = C A B` and every later Markov parameter is wrong;")
print("the corrected row is the same least squares with the full sum. fdi's error is that of its")
print(f"OKID stage (the model file's `identification.system_markov`); its realized 160-state model's")
print(f"Markov parameters are off by {fdi_err:.3e}.")
