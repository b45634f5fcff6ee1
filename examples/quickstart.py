"""mvis from Python in a minute: load a design, read its modes, plot its force
transmissibility, and sweep one damper parameter (a small study, one design per thread).

    python examples/quickstart.py [output folder]
"""

import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import mvis

REPO = Path(__file__).resolve().parent.parent
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("quickstart_out")
out.mkdir(parents=True, exist_ok=True)

sc = mvis.load(REPO / "scenarios" / "reference" / "three_parameter_cubic.toml")
modes = sc.modes()
print(f"{sc.title}: lowest mode {modes['frequency_hz'].min():.2f} Hz, "
      f"damping {modes['damping_ratio'].iloc[0]:.3f}")

t = sc.transmissibility(methods=["linear"])
fig, ax = plt.subplots(figsize=(8, 4.5))
for axis in ["fx", "fz", "mz"]:
    c = t[(t["input"] == axis) & (t["output"] == axis)]
    ax.loglog(c["frequency_hz"], c["magnitude"], label=f"{axis} → {axis}")
ax.set_xlabel("frequency [Hz]")
ax.set_ylabel("|T| (force transmissibility)")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
fig.savefig(out / "quickstart_transmissibility.png", dpi=120)

# A small study: the strut damping, one design per thread (the calls release the GIL).
def peak_db(damping):
    t = sc.with_values({"strut.damping_n_s_per_m": damping}).transmissibility(methods=["linear"])
    c = t[(t["input"] == "fz") & (t["output"] == "fz")]
    return damping, 20 * __import__("math").log10(c["magnitude"].max())

with ThreadPoolExecutor(max_workers=2) as pool:
    for damping, peak in pool.map(peak_db, [200.0, 400.0, 800.0]):
        print(f"damping {damping:6.1f} N·s/m: fz peak {peak:6.2f} dB")
print(f"wrote {out / 'quickstart_transmissibility.png'}")
